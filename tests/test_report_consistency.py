"""One report, read whole: every number printed in more than one place agrees with the one result
object (``result.json``) and with the stored trials; no interval or p-value below n = 5; a flight
that never settles reads "did not settle" in every table (synthetic trials, no simulator)."""

from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path

import pytest

from pregme.experiments.reproduce import ABLATION_TITLE, FAIR_TITLE, MISMATCH_TITLE, reproduce
from pregme.experiments.synthetic import synthetic_trial

NEVER_SETTLES = {"offset_m": 0.1}  # synthetic: 10 cm off on every axis, never inside the 5 cm band


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    extra = [("px4 (tuned)", "px4", NEVER_SETTLES), ("indi-failing", "indi", {"fail": "diverge"})]
    presets = [("pregme (tuned)", "pregme", NEVER_SETTLES)]
    report = reproduce(out, n_trials=2, quick=True, scenarios=("setpoint", "cart"), extra=extra, presets=presets,
                       trial_fn=synthetic_trial, backend="serial", progress=False)
    page = re.sub(r"<img [^>]+>|<style>.*?</style>", "", report.read_text(), flags=re.S)
    page = re.sub(r"</?(strong|code|a|em)\b[^>]*>", "", page)  # inline tags: gone; the others: a space
    chunks = page.split("<h2 id=")
    sections = {}
    for chunk in chunks[1:]:
        title, body = chunk.split(">", 1)[1].split("</h2>", 1)
        sections[html.unescape(title)] = _plain(body)
    return out, json.loads((out / "result.json").read_text()), _plain(chunks[0]), sections


def _plain(page: str) -> str:
    return re.sub(r"\s+", " ", html.unescape(re.sub(r"<[^>]+>", " ", page)))


def test_every_trial_is_counted_once_and_every_section_agrees(run):
    out, result, first, sections = run
    stored = [json.loads(p.read_text()) for p in out.rglob("record.json")]
    assert result["total"] == len(stored)  # every trial flown, each once (shared ones counted by the first part)
    assert len(result["failures"]) == sum(r["status"] != "OK" for r in stored)
    assert len(result["unsettled"]) == sum(r["status"] == "OK" and r["metrics"].get("settled_status") ==
                                           "did not settle" for r in stored)
    assert f"Trials: {result['total']}, each counted once" in first
    assert f"{len(result['failures'])} failed" in first and f"{len(result['unsettled'])} did not settle" in first
    parts = {p["part"]: p for p in result["parts"]}
    assert parts["fair benchmark"]["shared"] > 0 and parts["fair benchmark"]["trials"] > parts["fair benchmark"]["shared"]
    assert f"{parts['ablation']['trials']} flights" in _section(sections, ABLATION_TITLE)
    assert f"{parts['model error']['trials']} flights" in _section(sections, MISMATCH_TITLE)
    assert f"{parts['fair benchmark']['trials']} trials" in _section(sections, FAIR_TITLE)


def test_every_failure_is_shown_with_its_cause_where_it_was_flown(run):
    out, result, first, sections = run
    assert result["failures"]
    for f in result["failures"]:
        assert f["why"].startswith("tilt limit at ")  # the synthetic divergence's measured cause
        if f["part"] in ("experiments", "fair benchmark"):
            assert f["label"] in _section(sections, f"Scenario: {f['scenario']}"), f
    # px4 on the cart is flown by the fair benchmark only; its scenario section still names it
    assert "px4" in _section(sections, "Scenario: cart")


def test_setpoint_values_agree_between_table_i_and_the_fair_benchmark(run):
    out, _, first, sections = run
    t1 = {r["controller"]: r for r in json.loads((out / "table1.json").read_text()) if r["scenario"] == "setpoint"}
    fair = {r["label"]: r for r in json.loads((out / "fair.json").read_text())["rows"] if r["scenario"] == "setpoint"}
    assert fair["px4"]["mean_cm"] == pytest.approx(t1["px4"]["settled_mean_cm"])  # one rule, one number
    assert math.isnan(fair["px4 (tuned)"]["mean_cm"]) and t1["px4 (tuned)"]["did_not_settle"] == 2


def test_a_flight_that_never_settles_reads_did_not_settle_in_every_table(run):
    _, _, first, sections = run
    text = first + " ".join(sections.values())
    assert re.search(r"setpoint px4 \(tuned\) did not settle \(2 of 2\)", _section(sections, FAIR_TITLE))
    assert re.search(r"setpoint pregme \(tuned\) did not settle \(1 of 1\)", _section(sections, ABLATION_TITLE))
    assert re.search(r"pregme \(tuned\) did not settle \(1 of 1\)", _section(sections, MISMATCH_TITLE))


def test_no_interval_or_p_value_below_the_minimum_n(run):
    _, _, first, sections = run
    text = first + " ".join(sections.values())
    assert not re.search(r"\d\.\d+ \[-?\d+\.\d+, -?\d+\.\d+\]", text)  # "3.38 [3.38, 3.38]"
    assert not re.search(r"\bp\s*=\s*\d", text)
    assert "no interval or test" in text


def _section(sections: dict, title: str) -> str:
    return sections[title]
