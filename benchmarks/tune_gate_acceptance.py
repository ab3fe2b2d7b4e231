"""How often the certify gate lets a CMA-ES candidate fly around the PreGME family's start (issue 11 item 5).

For each initial step ``sigma0`` it draws the first generation of ``--runs`` CMA-ES searches (the tuner's
population, generators seeded 0, 1, ...) around the start the tuner uses (:func:`certified_start`: the
``tuned`` preset where the defaults fail), and counts the candidates that pass: the full gate
(Theorems 1-2, margins, feasibility) on the raw candidate, the full gate after the theorem repair
(:func:`theorem_repair`, what ``pregme tune`` flies), and the stability half alone (``--gate-checks margins
feasibility``) on the raw candidate. Nothing flies.

    python benchmarks/tune_gate_acceptance.py [--controller pregme] [--sigmas 0.2 0.05] [--runs 3]

Measured (3 x 8 candidates per sigma0; full gate raw / repaired / margins + feasibility raw): around
the shipped ``tuned`` 0 / 0 / 1 at 0.2 and 2 / 3 / 10 at 0.05 (what refuses the repaired ones:
the attitude phase margin, the step's lowest rotor); around the margins-only ``tuned`` before it
0 / 0 / 1 and 0 / 8 / 12. The shipped preset sits closer to the margins (32.3° against 30°).
"""

from __future__ import annotations

import argparse
import collections
import re
import time

import cma
import numpy as np

from pregme.controllers.registry import parameter_space
from pregme.experiments import tune_controller as tc


def _kind(failure: str) -> str:
    """A failure line without its axis and numbers, e.g. ``position: gain margin up``."""
    head, _, tail = failure.partition(": ")
    if " condition (" in failure:
        return failure.split("[")[0] + " condition (" + failure.split(" condition (")[1][0] + ")"
    return head.split("[")[0] + ": " + re.split(r" -?\d", tail)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="pregme")
    ap.add_argument("--vehicle", default="paper")
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.2, 0.05])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--population", type=int, default=tc.POPULATION)
    args = ap.parse_args()
    space = parameter_space(args.controller)
    full = tc.certify_gate(args.controller, args.vehicle)
    half = tc.certify_gate(args.controller, args.vehicle, checks=("margins", "feasibility"))
    repair = tc.theorem_repair(args.controller, args.vehicle)
    start, info = tc.certified_start(space, full, space.defaults(), population=args.population, sigma0=0.2,
                                     search_seed=0, fallback=tc.fallback_start(space))
    print(f"{args.controller} on {args.vehicle}: start from {info['from']}")
    print("| sigma0 | candidates | full gate, raw | full gate, repaired | theorems hold, repaired "
          "| margins + feasibility, raw | what refuses the repaired ones (top 3) |")
    print("|---|---|---|---|---|---|---|")
    for sigma in args.sigmas:
        counts, why, t0 = collections.Counter(), collections.Counter(), time.perf_counter()
        for run in range(args.runs):
            rng = np.random.default_rng(run)
            es = cma.CMAEvolutionStrategy(space.to_unit(start), sigma, {
                "popsize": args.population, "bounds": [0.0, 1.0], "verbose": -9, "seed": float("nan"),
                "randn": lambda *shape: rng.standard_normal(shape)})
            for x in es.ask():
                raw = space.from_unit(np.clip(x, 0.0, 1.0), clip=True)
                fixed, _ = repair(raw)
                ok, _, failures = full(space.options(fixed))
                counts["n"] += 1
                counts["raw"] += full(space.options(raw))[0]
                counts["repaired"] += ok
                counts["theorems"] += not any("condition (" in f for f in failures)
                counts["half"] += half(space.options(raw))[0]
                why.update({_kind(f) for f in failures})
        n = counts["n"]
        top = "; ".join(f"{k} ({v})" for k, v in why.most_common(3)) or "-"
        print(f"| {sigma:g} | {n} | {counts['raw']} | {counts['repaired']} | {counts['theorems']} | {counts['half']} "
              f"| {top} |")
        print(f"<!-- sigma0 {sigma:g}: {time.perf_counter() - t0:.0f} s -->")


if __name__ == "__main__":
    main()
