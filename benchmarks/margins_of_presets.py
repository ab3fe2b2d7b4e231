"""The discrete-time margins of every tunable controller's defaults and shipped tuned preset: one
analysis for all (``pregme.controllers.peer_margins.analyse_controller_margins``), on the paper
vehicle at the robust row's timing (position samples at 100 Hz, the vehicle's 50 ms motor lag, no
sensor delay). Prints per row the worst gain, phase and delay margin over every loop and axis and
whether it passes 6 dB / 30 deg / 10 ms.

Usage::

    python benchmarks/margins_of_presets.py
"""

from __future__ import annotations

import json
import math
from importlib import resources

from pregme.controllers.peer_margins import analyse_controller_margins
from pregme.controllers.registry import parameter_space
from pregme.sim.plant import Plant

CONTROLLERS = ("pregme", "gme-linear", "baseline-2", "baseline-3", "px4", "indi")


def summary(report) -> str:
    ms = [r.margins for r in report.rows]
    if not all(m.stable for m in ms):
        return "unstable"
    g, p, d = min(m.gain_db for m in ms), min(m.phase_deg for m in ms), min(m.delay_s for m in ms)
    delay = ">50" if math.isinf(d) else f"{d * 1e3:.0f}"
    return f"gain {g:5.2f} dB  phase {p:5.1f} deg  delay {delay:>3} ms  {'pass' if report.ok else 'FAIL'}"


def main() -> None:
    info = Plant().vehicle_info
    root = resources.files("pregme.experiments").joinpath("presets/tuned")
    for c in CONTROLLERS:
        space = parameter_space(c)
        rows = [("defaults", space.defaults(info if space.vehicle_defaults else None))]
        for name in (f"{c}.json", f"{c}-robust.json"):
            if root.joinpath(name).is_file():
                rows.append((f"presets/tuned/{name}", json.loads(root.joinpath(name).read_text())["values"]))
        for what, values in rows:
            print(f"{c:11s} {what:30s} {summary(analyse_controller_margins(c, info, **space.options(values)))}")


if __name__ == "__main__":
    main()
