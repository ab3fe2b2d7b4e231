"""The report's section "Simulation against the real flights", from the stored records.

:func:`section` takes the prediction record of :func:`pregme.experiments.real_flights.predict`
(and optionally the calibration record of :func:`pregme.experiments.calibrate.calibrate`) and
returns Markdown: the calibration's targets and fit, the held-out prediction beside the real
numbers with each criterion and miss stated, and each controller's sensitivity to each effect.
Self-contained: it flies nothing and imports nothing from the simulator.
:func:`shipped_section` renders the records shipped beside the ``lab`` profile.
"""

from __future__ import annotations


def _f(x, nd: int = 2) -> str:
    return "—" if x is None else f"{x:.{nd}f}"


def _axes(v) -> str:
    return "—" if v is None else " / ".join("—" if x is None else f"{x:.2f}" for x in v)


def calibration_section(cal: dict) -> str:
    lines = ["### The calibration (Baselines I and II only)", "",
             f"Command `{cal['command']}` at commit `{cal.get('commit') or 'unknown'}`, training seeds "
             f"{cal['seeds']}, {cal['budget']['evaluations']} evaluations ({cal['budget']['trials']} trials, "
             f"{cal['budget']['wall_s']:.0f} s on {cal['budget']['workers']} threads). Objective: "
             f"{cal['objective']} (REG_WEIGHT = {cal['reg_weight']:g}); fitted: "
             + ", ".join(f"`{k}`" for k in cal["fitted"]) + " (the most sensitive); the rest stay at their priors.", "",
             "| target | real (cm) | prior (cm) | fit (cm) | fit ÷ real |", "|---|---|---|---|---|"]
    for t, real in cal["targets_cm"].items():
        fit = cal["fit_sim_cm"][t]
        lines.append(f"| {t} | {real:g} | {cal['prior_sim_cm'][t]:.2f} | {fit:.2f} | {fit / real:.2f} |")
    lines += ["", "| magnitude | prior | fit |", "|---|---|---|"]
    for k in cal["fitted"]:
        lines.append(f"| `{k}` | {cal['prior'][k]:g} | {cal['fit'][k]:.4g} |")
    lines += ["", "Sensitivity of each target, d ln(target) / d(magnitude / its range), at the priors:", "",
              "| magnitude | " + " | ".join(cal["targets_cm"]) + " |", "|---" * (1 + len(cal["targets_cm"])) + "|"]
    for k, row in sorted(cal["sensitivity"].items(), key=lambda kv: -sum(abs(v) for v in kv[1].values())):
        lines.append(f"| `{k}` | " + " | ".join(f"{row[t]:+.3f}" for t in cal["targets_cm"]) + " |")
    return "\n".join(lines) + "\n"


def prediction_section(rec: dict) -> str:
    labels = rec["labels"]
    real = rec["real"]
    plants = list(rec["tables"])
    lines = ["### The held-out prediction", "",
             f"Seeds {rec['seeds'][0]}–{rec['seeds'][-1]}; overall: mean over trials of each trial's mean ‖e‖ in "
             "the scored window; per axis: mean and SD of |e_i| over all scored samples (cm). Real: the paper's "
             "flights (PreGME per axis; the baselines' overall means read off its raincloud plots).", ""]
    head = "| scenario | controller | real overall | " + " | ".join(f"{p} overall" for p in plants) + \
        " | real per-axis mean (SD) | " + " | ".join(f"{p} per-axis mean (SD)" for p in plants) + " |"
    lines += [head, "|---" * (4 + 2 * len(plants)) + "|"]
    for scen in rec["tables"][plants[0]]:
        for ctrl in labels:
            if ctrl not in rec["tables"][plants[0]][scen]:
                continue
            r = real.get(scen, {}).get(ctrl if ctrl != "pregme (tuned)" else "_", {})
            ro = r.get("overall")
            rax = f"{_axes(r['axis_mean'])} ({_axes(r['axis_sd'])})" if r.get("axis_mean") else "—"
            cells = [_f(rec["tables"][p][scen][ctrl]["overall"]) for p in plants]
            axes = [f"{_axes(rec['tables'][p][scen][ctrl]['axis_mean'])} ({_axes(rec['tables'][p][scen][ctrl]['axis_sd'])})"
                    for p in plants]
            lines.append(f"| {scen} | {labels[ctrl]} | {_f(ro, 2) if ro is not None else '—'} | " + " | ".join(cells)
                         + f" | {rax} | " + " | ".join(axes) + " |")
    for p in plants:
        crit = rec["criteria"][p]
        n_pass = sum(1 for c in crit if c["pass"])
        lines += ["", f"Criteria on `{p}`: {n_pass} of {len(crit)} pass.", "", "| criterion | sim | real | result |",
                  "|---|---|---|---|"]
        for c in crit:
            sim = c["sim"] if not isinstance(c["sim"], list) else " < ".join(_f(x) for x in c["sim"])
            rl = c["real"] if not isinstance(c["real"], list) else " < ".join(f"{x:g}" for x in c["real"])
            extra = f" (×{c['ratio']:.2f})" if "ratio" in c else (f" (miss {c['miss']:+.2f} cm)" if "miss" in c else "")
            name = c["criterion"].replace("|", "\\|")  # a table cell: |e_x| would split it
            lines.append(f"| {name} | {sim if isinstance(sim, str) else _f(sim)}{extra} | {rl} | "
                         f"{'pass' if c['pass'] else '**miss**'} |")
    sens = rec.get("sensitivity")
    if sens:
        tab = sens["table"]
        base = tab["all"]
        lines += ["", f"### Sensitivity of each controller to each effect (`{sens['plant']}`, seeds {sens['seeds']})", "",
                  "Overall mean error (cm) with every effect on, and the change when one effect is switched off.", ""]
        cols = [(s, c) for s in base for c in base[s]]
        lines.append("| plant | " + " | ".join(f"{s} {labels.get(c, c)}" for s, c in cols) + " |")
        lines.append("|---" * (1 + len(cols)) + "|")
        lines.append("| all effects | " + " | ".join(_f(base[s][c]) for s, c in cols) + " |")
        for name, t in tab.items():
            if name == "all":
                continue
            cells = []
            for s, c in cols:
                a, b = base[s][c], t[s][c]
                cells.append("—" if a is None or b is None else f"{b - a:+.2f}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    rch = rec.get("reach")
    if rch:
        tab = rch["table"]
        scen = list(tab["base"])
        lines += ["", f"### Can any magnitude close PreGME's miss? (`{rch['plant']}`, seeds {rch['seeds']})", "",
                  "PreGME's (paper preset) overall mean error with one magnitude at the end of its plausible "
                  "range, the others as in the profile. Nothing here is fitted.", "",
                  "| magnitude at | " + " | ".join(f"{s} (cm)" for s in scen) + " |", "|---" * (1 + len(scen)) + "|"]
        rows = sorted(tab.items(), key=lambda kv: -sum((v or 0.0) for v in kv[1].values()))
        for name, row in rows:
            lines.append(f"| {name} | " + " | ".join(_f(row[s]) for s in scen) + " |")
        for s in scen:
            r = rec["real"][s]["pregme"]["overall"]
            best_name, best = max(((n, row[s]) for n, row in tab.items() if row[s] is not None), key=lambda x: x[1])
            need = (1.0 - 0.30) * r
            verdict = ("reaches" if best >= need else "does not reach")
            lines.append("")
            lines.append(f"{s}: the largest, `{best_name}`, gives {best:.2f} cm, which {verdict} the criterion's lower "
                         f"end {need:.2f} cm (real {r:g} cm).")
    return "\n".join(lines) + "\n"


def section(prediction: dict, calibration: dict | None = None) -> str:
    """The whole section, Markdown (Table I, wherever the report shows it, is the paper's simulation)."""
    parts = ["## Simulation against the real flights", "",
             "The paper's staff, mixology and cart numbers are real flights (Pixhawk 4, Vicon over 5 GHz Wi-Fi); "
             "its Table I is its own simulation. `ideal` is the rigid-body plant; `lab` adds the effects of "
             "`pregme.scenarios.plant_effects`, calibrated on the baselines' real numbers only "
             "(docs/real-flights.md).", ""]
    if calibration:
        parts.append(calibration_section(calibration))
    parts.append(prediction_section(prediction))
    return "\n".join(parts)


def shipped_section() -> str:
    """The section from the records shipped with the ``lab`` profile (``scenarios/plants/``:
    ``lab_prediction.json`` by ``pregme real-flights``, ``lab_calibration.json`` by ``pregme calibrate``)."""
    import json
    from importlib import resources

    root = resources.files("pregme.scenarios").joinpath("plants")
    pred = json.loads(root.joinpath("lab_prediction.json").read_text())
    cal_file = root.joinpath("lab_calibration.json")
    cal = json.loads(cal_file.read_text()) if cal_file.is_file() else None
    return section(pred, cal)
