"""The paper-vs-public-code comparison: ablation options, effect and ordering arithmetic, the section."""

from __future__ import annotations

import math

import pytest

from pregme.experiments import flight_comparison as fc


def _row(vehicle, scenario, controller, value, failed=0, ratio=math.nan):
    compared = "steady_mean_cm" if scenario == "setpoint" else "mean_cm"
    return {"vehicle": vehicle, "scenario": scenario, "controller": controller, "trials": 2, "failed": failed,
            "mean_cm": value, "sd_cm": 1.0, "max_cm": 2 * value, "steady_mean_cm": value,
            "ratio_to_px4": ratio, "paper_ratio_to_px4": math.nan, "compared": compared}


def test_every_ablation_builds_a_controller_on_both_vehicles():
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant

    for vehicle in fc.VEHICLES:
        info = Plant(vehicle=vehicle).vehicle_info
        for d in fc.DIFFERENCES:
            if d.ablation is not None:
                make_controller(fc.ABLATION_BASE, info, **d.ablation)


def test_specs_have_unique_keys_and_one_label_per_ablation():
    specs = fc.comparison_specs(2, 1, scenarios=["setpoint", "circle"])
    keys = [s.key for s in specs]
    assert len(keys) == len(set(keys))
    labels = {s.label for s in specs}
    assert set(fc.COMPARISON_CONTROLLERS) <= labels
    assert sum("~" in label for label in labels) == sum(d.ablation is not None for d in fc.DIFFERENCES)


def test_ablation_effect_is_the_geometric_mean_ratio_over_scenarios_flown():
    d = next(d for d in fc.DIFFERENCES if d.ablation is not None)
    label = fc.ablation_label(d)
    rows = [_row("paper", "circle", fc.ABLATION_BASE, 2.0), _row("paper", "figure8", fc.ABLATION_BASE, 4.0),
            _row("paper", "circle", label, 1.0), _row("paper", "figure8", label, 8.0),
            _row("paper", "setpoint", fc.ABLATION_BASE, 1.0), _row("paper", "setpoint", label, math.nan, failed=2)]
    e = fc.ablation_effects(rows)[(d.key, "paper")]
    assert e["ratio"] == pytest.approx(1.0)  # sqrt(0.5 · 2)
    assert e["scenarios"] == 2 and e["failed"] == 2 and e["trials"] == 6


def test_ordering_needs_every_table1_task_below_px4():
    rows = [_row("q940", s, "pregme", 1.0, ratio=r) for s, r in (("setpoint", 0.4), ("circle", 0.5), ("figure8", 0.9))]
    rows += [_row("q940", s, "pregme-flight", 1.0, ratio=r) for s, r in (("setpoint", 0.4), ("circle", 1.2), ("figure8", 0.9))]
    o = fc.table1_ordering(rows)
    assert o[("q940", "pregme")]["reproduces"] is True
    assert o[("q940", "pregme-flight")]["reproduces"] is False
    assert ("q940", "px4") not in o


def test_section_names_every_difference_and_the_ordering():
    rows = [_row("paper", "circle", fc.ABLATION_BASE, 2.0), _row("paper", "circle", "pregme", 1.0, ratio=0.5)]
    text = fc.paper_vs_code_markdown(rows)
    assert text.startswith("## Paper vs public code")
    for d in fc.DIFFERENCES:
        assert d.topic in text
    assert "Table I ordering" in text


def test_run_comparison_rejects_bad_counts(tmp_path):
    from pregme.errors import ConfigError

    with pytest.raises(ConfigError, match="n_trials"):
        fc.run_comparison(tmp_path, n_trials=-1)


def test_report_section_text_has_no_heading_but_both_tables(monkeypatch):
    rows = [_row("paper", "circle", fc.ABLATION_BASE, 2.0), _row("paper", "circle", "pregme", 1.0, ratio=0.5)]
    monkeypatch.setattr(fc, "comparison_rows", lambda recs, ablations=False: rows)
    text = fc.report_section_text({"paper": []})
    assert not text.startswith("#")
    assert "| vehicle | scenario | controller |" in text and "| difference | paper |" in text


def test_failed_trials_are_listed_with_their_reason_and_ablations_left_out():
    def rec(label, status, message="", seed=0):
        return {"spec": {"label": label, "scenario": "cart", "seed": seed}, "status": status, "message": message}

    recs = {"q940": [rec("pregme-flight-latest", "DIVERGED", "tilt beyond 80 deg at t=11.620 s"),
                     rec("pregme", "OK"), rec(fc.ablation_label(fc.DIFFERENCES[0]), "CRASHED", "x")]}
    text = fc.failed_trials_markdown(recs)
    assert "| q940 | cart | pregme-flight-latest | 0 | diverged | tilt beyond 80 deg at t=11.620 s |" in text
    assert "~" not in text and "| pregme |" not in text
    assert fc.failed_trials_markdown({"paper": [rec("pregme", "OK")]}).startswith("No trial")


def test_section_tables_keep_their_column_count_in_the_report_markdown():
    from pregme.report.html import markdown_to_html

    rows = [_row("paper", "circle", fc.ABLATION_BASE, 2.0), _row("paper", "circle", "pregme", 1.0, ratio=0.5)]
    text = fc.paper_vs_code_markdown(rows)
    for block in text.split("\n\n"):
        lines = [ln for ln in block.splitlines() if ln.startswith("|")]
        if lines:
            assert len({ln.count("|") for ln in lines}) == 1, block
    html = markdown_to_html(text.split("\n", 1)[1])
    assert html.count("<table>") == 2


def test_cli_writes_the_comparison_for_both_vehicles(tmp_path):
    from pregme.cli import main

    rc = main(["compare-flight", "--out", str(tmp_path), "--trials", "1", "--ablation-trials", "0",
               "--scenario", "setpoint", "--duration", "1.0", "--workers", "1"])
    assert rc == 0
    text = (tmp_path / "comparison.md").read_text()
    assert "| paper | setpoint | pregme-flight |" in text and "| q940 | setpoint | pregme-flight-latest |" in text
    assert main(["compare-flight", "--out", str(tmp_path), "--trials", "-1"]) == 2


def test_an_output_directory_keeps_to_one_vehicle(tmp_path):
    from pregme.errors import ConfigError

    fc.claim_vehicle(tmp_path / "a", "q940")
    fc.claim_vehicle(tmp_path / "a", "q940")  # same vehicle: fine
    with pytest.raises(ConfigError, match="q940"):
        fc.claim_vehicle(tmp_path / "a", "paper")
    (tmp_path / "b" / "trials").mkdir(parents=True)  # unmarked trials are the paper vehicle's
    fc.claim_vehicle(tmp_path / "b", "paper")
    with pytest.raises(ConfigError, match="paper"):
        fc.claim_vehicle(tmp_path / "b", "q940")


def test_table_cli_flies_on_the_chosen_vehicle_and_guards_its_folder(tmp_path):
    from pregme.cli import main

    out = tmp_path / "t"
    args = ["table", "--trials", "1", "--duration", "1", "--extra", "pregme-flight", "--workers", "1",
            "--no-progress", "--out", str(out)]
    assert main(args + ["--vehicle", "q940"]) == 0
    assert (out / "vehicle.txt").read_text().strip() == "q940"
    assert main(args) == 2  # the paper vehicle would reuse q940's trials
    assert main(args + ["--vehicle", "q941"]) == 2
