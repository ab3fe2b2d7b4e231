"""The report's fixed words: the glossary's terms, the options table, the commands that reproduce it
(plain text from plain values; ``experiments`` computes, this says)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: Every term the report uses that is not plain English, defined once.
TERMS = {
    "`<controller> (tuned)`": "the controller at the parameters our tuner found (`pregme tune`, CMA-ES on training "
                              "seeds); not the paper's values",
    "`pregme-checked`": "the hand-derived preset (formerly named `pregme-tuned`): chosen by hand to pass the extended "
                        "checker on both vehicles; not the tuner's `pregme (tuned)`",
    "`<row>~<variant>`": "the row before `~` with one change: an ablation switch (`~no-eso`), or in the model-error "
                         "sweep a plant that differs from the one the controller is told (`~payload=1`)",
    "extended checker": "`pregme check-params` (`pregme.control.certify`): the paper's Theorems 1-2 plus stability "
                        "margins and actuator feasibility of a configuration on a vehicle",
    "certified": "passes the extended checker",
    "settled window": "the fixed window every comparison scores on setpoint, the same for every controller: from "
                      "6 s after the step (`settled_from_s` = 8 s) to the end of the flight",
    "did not settle": "the error never entered the 5 cm band (ρ∞) on every axis: the flight has no settled "
                      "value, in every table and test",
    "entry time": "when the error first enters the 5 cm band; the paper's setpoint statistic starts there",
    "failed": "the flight stopped early; its cause is measured by the simulator (tilt limit, missed grasp, hit the "
              "ground, flew away, non-finite state)",
    "missed grasp": "at a scripted grasp the gripper was more than 5 cm from the object's grasp point",
    "circle-offset, figure8-offset": "circle and figure8 starting 0.3 m off the reference",
    "grab": "circle with an unannounced payload grabbed in flight",
    "Lemma's bound": "the paper's lower bound on the preset rate c (its Lemma), computed in `cpp/include/pregme/limits.hpp`",
    "n < 5": "too few trials for an interval or a test: the report prints the mean alone",
}


def options_markdown(configured: Sequence[tuple[str, str, dict]]) -> str:
    """Each configured row's options as a table, numbers rounded to 4 significant digits (units as the
    controller's config documents them: SI; PX4 parameters in PX4's own units)."""
    lines = []
    for label, name, opts in configured:
        flat = _flatten(opts)
        lines += [f"**{label}**: `{name}` with", "", "| option | value |", "|---|---|"]
        lines += [f"| `{k}` | {_rounded(v)} |" for k, v in flat]
        lines.append("")
    lines.append("The rows `<controller> (tuned)` are results of `pregme tune` (CMA-ES on training seeds, see "
                 "`pregme.experiments.tune_controller`), not presets of the paper. Units: SI (m, s, rad; gains in "
                 "their SI units); `MPC_*`/`MC_*` are PX4 v1.13 parameters in PX4's units. Full precision: "
                 "`presets/tuned/<controller>.json`.")
    return "\n".join(lines)


def _flatten(opts: dict, prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in opts.items():
        if isinstance(v, dict):
            out += _flatten(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def _rounded(v: Any) -> str:
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return str(v)
    if isinstance(v, (int, float)):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        vals = [_rounded(x) for x in v]
        return vals[0] + " (each axis)" if len(set(vals)) == 1 and len(vals) > 1 else ", ".join(vals)
    return str(v)


def reproduction_markdown(n_trials: int, quick: bool, out_dir) -> str:
    """The exact commands behind this report and its parts."""
    trials = f"--trials {n_trials}"
    return "\n".join([
        "- Install (Python ≥ 3.11, a C++17 compiler, CMake): `pip install .` in a clone of the repository "
        "(`pip install '.[test,tune]'` for the tests and the tuner).",
        f"- This report: `pregme reproduce {trials}{' --quick' if quick else ''} --out {out_dir}` (a rerun "
        "resumes: stored trials are reused); the full run: `pregme reproduce --trials 10`.",
        f"- The ablation alone: `python benchmarks/ablation_sweep.py {trials} --out OUT` (from a clone).",
        f"- The model-error sweep alone: `pregme mismatch {trials} --out OUT`.",
        "- A tuned preset: `pregme tune --controller NAME` (training seeds only; `--tuned FILE` flies it here).",
        "- Every number of the first screen is in `result.json` beside this file.",
    ])


def standing_differences(findings: Sequence[str]) -> list[str]:
    """The differences from the paper that hold for every run (Markdown bullets); ``findings``: the
    measured facts of the first screen (the observers' bandwidth), repeated here word for word."""
    return [
        "**Simulation against real flight**: staff, mixology and cart were real flights in the paper (ten "
        "repeated trials each for the staff and the mixology); here they are MuJoCo flights of a modelled "
        "vehicle (DESIGN.md, models/README), with modelled sensors. Table I was itself a simulation in the "
        "paper, but of a different simulator and vehicle model.",
        *(f"**{f.split(':', 1)[0]}**:{f.split(':', 1)[1]}" for f in findings),
        "**Ours, not the paper's**: `pregme-checked` (gains, observers and ω_d filter derived by hand to pass "
        "the extended checker on both vehicles, `pregme.control.config`) and the rows `<controller> (tuned)` "
        "(our CMA-ES tuner, `pregme tune`).",
        "**Setpoint numbers**: beside the paper's Table I we print its statistic (the mean from the moment the "
        "error first enters the ρ∞ band), with each controller's entry time and its largest error after entry; "
        "every comparison of ours scores the settled window instead, the same for every controller "
        "(docs/report.md).",
        "**Real-flight numbers**: the paper's per-axis errors are PreGME's only, and its Baseline I/II "
        "overall means are read off raincloud plots (rounded to the cm).",
    ]


#: Our departures from the paper's literal reading (defaults of every PreGME-family controller), keyed
#: by the ablation row that flies the paper's reading; the report adds each row's measured effect.
DEPARTURES = {
    "pregme~commanded-input":
        "**Observer input** (not the paper's literal reading): every PreGME-family controller feeds its ESOs the "
        "allocated, saturated rotor thrusts passed through the vehicle's first-order motor lag, the input that "
        "actually acts (DESIGN.md); the paper's u read literally is the commanded input without lag, flown as the "
        "row `pregme~commanded-input` (`motor_model=False`).",
    "pregme~fixed-c":
        "**Preset rate c chosen per manoeuvre** (beyond the paper, whose c is fixed): at each (re)start c is the "
        "largest value up to the configured one whose preset fits the tilt limit (45°), the thrust limits, the "
        "motor lag and the restarted attitude envelope, and at least the Lemma's bound (`limits.hpp`); the "
        "attitude envelope restarts with the position manoeuvre and the position law's thrust vector is "
        "tilt- and thrust-limited. The paper's fixed c is the row `pregme~fixed-c` (`feasible_preset=False`).",
    "pregme~no-envelope":
        "**The envelope's part** in that choice (the Lemma's lower bound on c and the attitude-step bound) is "
        "switched off in the row `pregme~no-envelope` (`envelope_shaping=False`): PreGME's laws never read ρ(t), "
        "so this is the only way the envelope acts on the flight.",
}
