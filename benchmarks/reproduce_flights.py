"""How many flights ``pregme reproduce`` flies, with the sections sharing stored flights (issue 24).

    python benchmarks/reproduce_flights.py --trials 10 --out /tmp/reproduce-count
    python benchmarks/reproduce_flights.py --real --quick [--no-share] --out DIR   # timed, real flights

Runs ``pregme reproduce --trials N`` (default extras, every section) with the simulator replaced by
made-up flights (:func:`pregme.experiments.synthetic.synthetic_trial` of the same scenario,
controller, seed, duration and options), counts what each sweep would have flown before sharing
(every trial not already stored under its own key in its own sweep directory) and what it flies now,
and prints the totals and the per-section timing line. Exact and independent of the machine's load;
the timing line's seconds are only those of the made-up run (figures and report included).
``--real`` flies the simulator (``--quick``: the quick run); ``--no-share`` makes every sweep fly all it
does not hold itself, as before the sweeps shared flights, for a before/after timing.

Measured (``--trials 10``, the default extras; 2 cores shared with other jobs, so the seconds are
loose): reproduce 940 trials, all flown; fair benchmark 840 trials, 50 flown (the rest are the
main sweep's, same keys, as before); ablation 720 trials, 480 flown (240 shared: its full-controller
and own-tuned rows are the main sweep's rows); mismatch 1248 trials, 1170 flown (78 shared: the
nominal plant). In all 2958 flights before sharing, 2640 now. With made-up flights the figures,
tables and report took 510 s of 747 s.

Real flights (``--real``, worker processes; the load of the shared machine changed between the runs,
so compare the flight counts, not the seconds): ``--quick`` 348 flights in 99 s with ``--no-share``,
311 in 93 s sharing; ``--trials 2`` 758 flights in 270 s with ``--no-share``, 684 in 146 s sharing.
Both times ``table1.csv``, ``experiments.csv``, ``fair.json``, ``ablation/ablation.json`` and
``mismatch/mismatch.json`` came out byte-identical.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time

import pregme.sim.runner as runner
from pregme.cli import main as cli_main
from pregme.experiments import sweep
from pregme.experiments.sweep import TrialSpec, shared_flights
from pregme.experiments.synthetic import synthetic_trial


def made_up_trial(scenario, controller, *, seed, duration_s=None, vehicle="paper", controller_options=None, **_):
    return synthetic_trial(TrialSpec(str(scenario), str(controller), seed, duration_s=duration_s,
                                     controller_options=dict(controller_options or {})))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=10, help="trials per scenario and controller (default 10)")
    p.add_argument("--out", default=None, help="output directory (default: a temporary one)")
    p.add_argument("--real", action="store_true", help="fly the simulator (worker processes), not made-up flights")
    p.add_argument("--quick", action="store_true", help="pregme reproduce --quick")
    p.add_argument("--no-share", action="store_true", help="no sharing between sweeps (as before issue 24)")
    args = p.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="reproduce-count-")
    argv = ["reproduce", "--out", out, "--no-progress"] + (["--quick"] if args.quick else ["--trials", str(args.trials)])
    if not args.real:
        runner.run_trial = made_up_trial  # run_real_trial and mismatch_trial import it when they fly
        argv += ["--backend", "serial"]  # the made-up flights live in this process
    if args.no_share:
        sweep._share_flights = lambda todo, out_dir, trial_fn: (todo, [])
    start = time.perf_counter()
    with shared_flights() as share, contextlib.redirect_stdout(io.StringIO()):
        cli_main(argv)
    took = time.perf_counter() - start
    before = sum(s["flown"] + s["shared"] for s in share.sweeps)
    after = sum(s["flown"] for s in share.sweeps)
    for s in share.sweeps:
        print(f"{s['desc']:>16}: {s['trials']:5d} trials, flown before sharing {s['flown'] + s['shared']:5d}, "
              f"now {s['flown']:5d}")
    print(f"flights: {before} before sharing, {after} now ({before - after} shared)")
    print(share.timing_line(took))


if __name__ == "__main__":
    main()
