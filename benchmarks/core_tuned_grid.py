"""The grid search behind the first ``tuned`` preset (before issue 11 re-derived it against the extended
checker; ``tuned_preset_search.py`` is the search behind today's), on training seeds.

Flies PreGME with the paper's gains and envelopes and faster observers, ε_v × ε_ω on a small grid
(α = 1), in the setpoint, circle, mixology and staff scenarios, on training seeds (disjoint from the
evaluation seeds 0..N-1 that the tables use), and prints per pair: trials ok, the mean position
error (steady-state mean for setpoint) and the attitude observer's RMSE against the simulator's
ground truth, plus whether the pair passes the Theorem 1-2 checker. The preset is the pair with the
lowest observer error whose position error is no worse than its neighbours'.

    python benchmarks/core_tuned_grid.py [--seeds 2] [--workers 2]

(The CMA-ES search over more parameters is ``pregme tune``; its result is the ``pregme (tuned)`` row.)
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from pregme.control import check_conditions, get_preset
from pregme.experiments.sweep import training_seeds
from pregme.sim.runner import run_trial

SCENARIOS = ("setpoint", "circle", "mixology", "staff")
EPS_V = (0.02, 0.05)
EPS_W = (0.01, 0.03, 0.06)


def candidate(eps_v: float, eps_w: float):
    return get_preset("paper").replace(name=f"grid-{eps_v}-{eps_w}",
                                       position={"alpha": (1.0,) * 3, "eps": (eps_v,) * 3},
                                       attitude={"alpha": (1.0,) * 3, "eps": (eps_w,) * 3})


def fly(job):
    eps_v, eps_w, scenario, seed = job
    r = run_trial(scenario, "pregme", seed=seed, controller_options={"config": candidate(eps_v, eps_w)})
    m = r.metrics
    err = m.get("steady_mean_err_cm") if scenario == "setpoint" else m.get("mean_err_cm")
    return eps_v, eps_w, r.status.name, err, m.get("eso_rmse_w")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="training seeds per scenario")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    jobs = [(ev, ew, sc, s) for ev, ew in itertools.product(EPS_V, EPS_W)
            for sc in SCENARIOS for s in training_seeds(args.seeds)]
    with ProcessPoolExecutor(args.workers) as ex:
        results = list(ex.map(fly, jobs))
    print(f"{'eps_v':>6} {'eps_w':>6} {'ok':>6} {'pos err (cm)':>13} {'ESO rmse w (rad/s2)':>20} checker")
    for ev, ew in itertools.product(EPS_V, EPS_W):
        rows = [r for r in results if r[:2] == (ev, ew)]
        ok = [r for r in rows if r[2] == "OK"]
        passes = check_conditions(candidate(ev, ew)).ok
        print(f"{ev:>6} {ew:>6} {len(ok):>3}/{len(rows):<2} {np.mean([r[3] for r in ok]):>13.3f} "
              f"{np.mean([r[4] for r in ok]):>20.3f} {'pass' if passes else 'FAIL'}")


if __name__ == "__main__":
    main()
