"""What each part of PreGME buys: the one-switch ablations on evaluation seeds (issue 12 item 3).

    python benchmarks/ablation_sweep.py --trials 6 --workers 2 --out results/ablation

Flies :mod:`pregme.experiments.ablation` (the full controller at the shipped tuned ``pregme`` preset, else
the defaults, and each variant with one part taken away) on its nine scenarios, full flights, and prints
the overall table (pooled over scenarios and seeds, Holm-adjusted), the findings in words and every cell.
``--base tuned`` takes the hand-tuned ``tuned`` preset (certified by the extended checker; not the equal-budget one) as the
base values instead. Stored trials are reused: a rerun resumes.
"""

from __future__ import annotations

import argparse
import time

from pregme.experiments import ablation as ab


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=6, help="evaluation seeds 0..N-1 (default 6)")
    p.add_argument("--scenarios", nargs="+", default=list(ab.SCENARIOS))
    p.add_argument("--base", choices=("shipped", "tuned"), default="shipped",
                   help="base values: the shipped tuned preset (else defaults), or the hand-tuned 'tuned' preset")
    p.add_argument("--presets", default=None, metavar="DIR",
                   help="tuned presets (<controller>.json, the tuner's format) instead of the shipped ones")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--backend", default="threads")
    p.add_argument("--out", default="results/ablation")
    args = p.parse_args()
    base = None if args.base == "shipped" else ab.Base(
        {"preset": "tuned"}, "the hand-tuned `tuned` preset (`pregme-checked`'s certified values; not the "
        "equal-budget tuner's)", False)
    presets = None
    if args.presets:
        from pathlib import Path

        from pregme.experiments.tune_controller import load_preset

        presets = [load_preset(f) for f in sorted(Path(args.presets).glob("*.json"))]
    start = time.perf_counter()
    result, base, rows = ab.run_ablation(args.out, n_trials=args.trials, scenarios=args.scenarios, base=base,
                                         presets=presets,
                                         workers=args.workers, backend=args.backend, progress=False)
    took = time.perf_counter() - start
    print(f"{len(rows)} rows x {len(args.scenarios)} scenarios x seeds 0-{args.trials - 1} = "
          f"{len(rows) * len(args.scenarios) * args.trials} flights, {took:.0f} s ({args.workers} workers)")
    print(ab.overall_markdown(result))
    for line in ab.summary_sentences(result, base):
        print(f"- {line}")
    print()
    print(ab.cells_markdown(result))


if __name__ == "__main__":
    main()
