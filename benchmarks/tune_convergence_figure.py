"""One convergence figure for several tuned rows: ``pregme tune`` presets (``<controller>-<row>.json``)
in, one panel per row, one line per search seed (``pregme.plotting.tuning``), out as a PNG; prints
each row's start, result, agreement and wall time.

Usage::

    python benchmarks/tune_convergence_figure.py results/tune/px4/px4-tuned.json \\
        results/tune/px4-robust/px4-robust.json --out convergence.png
"""

from __future__ import annotations

import argparse
import json

from pregme.plotting.tuning import save_convergence


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--out", default="convergence.png")
    args = ap.parse_args()
    records = [json.loads(open(p).read()) for p in args.presets]
    for r in records:
        a = r.get("agreement") or {}
        spread = f"{100 * a['spread']:.1f} % ({'agree' if a['agree'] else 'do not agree'} at 5 %)" if a else "-"
        per = ", ".join(f"seed {s['search_seed']}: {s['objective_cm']:.2f} cm in {s['wall_time_s']:.0f} s"
                        for s in r.get("searches", []))
        print(f"{r['label']}: start {r['start']['from']} {r['start']['objective_cm']:.2f} cm -> "
              f"{r['objective_cm']:.2f} cm (kept: {r['start']['kept']}); searches {per}; spread {spread}")
    print(f"wrote {save_convergence(records, args.out)}")


if __name__ == "__main__":
    main()
