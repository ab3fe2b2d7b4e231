"""Does the arm's joint drive decide the q940 outcomes? Fly the setpoint scenario on q940 with its
table's drive (the Ti5 SDF's: damping 0.5 N·m·s/rad, efforts 180/200/80/20/10/20 N·m, PD gains
P 85/95/50/10/5.5/10, D 0.65/0.65/0.55/0.20/0.18/0.28, I 0) and with the paper vehicle's stiffer PID
drive, and print each controller's outcome.

    python benchmarks/flight_q940_arm_gains.py [--seed 0] [--duration 6]
"""

from __future__ import annotations

import argparse

import pregme.sim.model_builder as mb



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=6.0)
    args = ap.parse_args()
    original = mb.load_parameters

    paper = original("paper")

    def with_paper_drive(vehicle: str = "paper") -> dict:
        p = original(vehicle)
        if vehicle.startswith("q940"):
            p["arm"]["drive"] = dict(paper["arm"]["drive"])
            p["arm_pid"] = dict(paper["arm_pid"])
        return p

    from pregme.sim.runner import run_trial

    for label, loader in (("q940 table (SDF arm drive)", original), ("paper vehicle's arm drive", with_paper_drive)):
        mb.load_parameters = loader
        for c in ("pregme", "pregme-checked", "pregme-flight", "pregme-flight-latest", "px4"):
            r = run_trial("setpoint", c, seed=args.seed, vehicle="q940", duration_s=args.duration)
            print(f"{label:36s} {r.one_line()}")
    mb.load_parameters = original


if __name__ == "__main__":
    main()
