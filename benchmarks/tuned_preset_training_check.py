"""The certified ``tuned`` preset's observers (ε_v, ε_w), re-checked on training seeds only.

The preset's ε were first picked by flying evaluation seeds 0-1 (``tuned_preset_search.py`` says
how). This script flies the 3 x 3 grid around them on the six training scenarios and training seeds
1 000 000-1 000 001 (never an evaluation seed), scores each point with the tuner's objective
(:func:`pregme.experiments.tune_controller.trial_cost`, cm) and says which points the extended
checker certifies on the paper vehicle.

    python benchmarks/tuned_preset_training_check.py [--out DIR] [--workers 2]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from pregme.control.certify import certify
from pregme.control.config import get_preset
from pregme.experiments import tune_controller as tc
from pregme.experiments.sweep import TrialSpec, run_sweep
from pregme.sim.plant import Plant

EPS_V = (0.05, 0.1, 0.2)
EPS_W = (0.0025, 0.005, 0.01)
SEEDS = (1_000_000, 1_000_001)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/tuned-training-check")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    info = Plant(vehicle="paper").vehicle_info
    specs, certified = [], {}
    for ev, ew in itertools.product(EPS_V, EPS_W):
        label = f"tuned eps_v={ev} eps_w={ew}"
        options = {"position": {"eps": [ev] * 3}, "attitude": {"eps": [ew] * 3}}
        certified[label] = certify(get_preset("tuned").replace(**options), info, vehicle_name="paper").ok
        specs += [TrialSpec(s, "pregme-checked", seed, label=label, controller_options=options)
                  for s, seed in itertools.product(tc.TRAINING_SCENARIOS, SEEDS)]
    tc.check_training_only(specs)
    rows: dict[str, dict] = {}
    for r in run_sweep(specs, args.out, trial_fn=tc.tuning_trial, workers=args.workers):
        row = rows.setdefault(r["spec"]["label"], {"cost": [], "p": [], "q": [], "failed": []})
        row["cost"].append(tc.trial_cost(r))
        if r["status"] != "OK":
            row["failed"].append(f"{r['spec']['scenario']} {r['spec']['seed']}: {r['status']}")
        row["p"].append(r["metrics"].get("envelope_violation_frac_p") or 0.0)
        row["q"].append(r["metrics"].get("envelope_violation_frac_q") or 0.0)
    print(f"{'point':32s} {'certified':>9s} {'objective cm':>12s} {'viol p %':>8s} {'viol q %':>8s}  failed")
    for label, row in sorted(rows.items(), key=lambda kv: np.mean(kv[1]["cost"])):
        print(f"{label:32s} {str(certified[label]):>9s} {np.mean(row['cost']):12.3f} {100 * np.mean(row['p']):8.2f} "
              f"{100 * np.mean(row['q']):8.2f}  {', '.join(row['failed']) or '-'}")


if __name__ == "__main__":
    main()
