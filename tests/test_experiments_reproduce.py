"""`pregme reproduce` / `pregme table` end to end on synthetic trials (fast, no simulator)."""

from __future__ import annotations

import base64
import dataclasses
import html
import json
import re
from pathlib import Path

import pytest

from pregme.cli import main
from pregme.experiments.reproduce import reproduce
from pregme.experiments.synthetic import synthetic_trial


def _links(page: Path) -> list[str]:
    return re.findall(r"(?:src|href)='([^'#]+)'", page.read_text())


def _captions(page: Path) -> list[str]:
    return [html.unescape(re.sub("<[^>]+>", "", c)) for c in re.findall(r"<figcaption>(.*?)</figcaption>",
                                                                           page.read_text())]


@pytest.mark.slow
def test_reproduce_writes_a_report_that_embeds_every_figure(tmp_path):
    report = reproduce(tmp_path, n_trials=2, quick=True, scenarios=("setpoint", "staff"),
                       trial_fn=synthetic_trial, ablation=False, mismatch=False, backend="serial", progress=False)
    text = report.read_text()
    embedded = re.findall(r"<img src='data:image/png;base64,([^']+)'", text)
    drawn = sorted((tmp_path / "figures").glob("*.png"))
    assert embedded and len(embedded) == len(drawn)  # every figure drawn is in the report, and nothing else
    assert sorted(base64.b64decode(e) for e in embedded) == sorted(p.read_bytes() for p in drawn)
    assert not [ln for ln in _links(report) if not ln.startswith("data:")]  # nothing needed beside it
    kinds = {p.stem.split("-", 1)[1] for p in drawn}
    # the rows beyond the paper's four (here the two ablation rows) go into the "-more" figures
    assert {k.removesuffix("-more") for k in kinds} == {"top", "3d", "error", "joints", "raincloud", "eso"}
    assert "Where our results differ from the paper" in text and "Quick run" in text
    rows = json.loads((tmp_path / "table1.json").read_text())
    # The paper's four, then the ablation rows of our departures from its literal reading.
    assert [r["controller"] for r in rows] == ["px4", "baseline-2", "baseline-3", "pregme",
                                               "pregme~commanded-input", "pregme~fixed-c", "pregme~no-envelope"]
    assert "row <code>pregme~commanded-input</code>" in text and "row <code>pregme~fixed-c</code>" in text
    assert "Measured on setpoint: pregme: 0/2 failed" in text
    assert rows[3]["paper_mean_cm"] == 2.35
    assert (tmp_path / "experiments.md").read_text().count("| staff (") == 3


@pytest.mark.slow
def test_reproduce_into_a_relative_folder_links_its_figures(tmp_path, monkeypatch):
    # The README's main command writes to the default, relative results/reproduce-quick.
    monkeypatch.chdir(tmp_path)
    report = reproduce("results/quick", n_trials=1, quick=True, scenarios=("circle",),
                       trial_fn=synthetic_trial, ablation=False, mismatch=False, backend="serial", progress=False,
                       single_file=False)
    links = _links(report)
    assert links
    for link in links:
        assert (tmp_path / "results" / "quick" / link).is_file(), link


@pytest.mark.slow
def test_cli_reproduce_and_table_on_synthetic_trials(tmp_path, capsys):
    assert main(["reproduce", "--synthetic", "--quick", "--scenarios", "circle", "--backend", "serial",
                 "--no-progress", "--extra", "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "report.html").is_file()
    assert main(["table", "--synthetic", "--trials", "1", "--duration", "1", "--backend", "serial",
                 "--no-progress", "--extra", "--out", str(tmp_path / "t")]) == 0
    out = capsys.readouterr().out
    assert "| pregme | PreGME |" in out and (tmp_path / "t" / "table1.csv").is_file()


@pytest.mark.parametrize("argv, message", [
    (["table", "--trials", "0"], "--trials=0"),
    (["table", "--duration", "nan"], "--duration=nan"),
    (["reproduce", "--scenarios", "moon"], "'moon'"),
    (["reproduce", "--extra", "nope"], "'nope'"),
])
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main(argv + ["--synthetic", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_report_lists_the_options_of_configured_extra_controllers(tmp_path):
    extra = [("pregme-fast", "pregme", {"position": {"eps": [0.05] * 3}})]
    report = reproduce(tmp_path, n_trials=1, quick=True, scenarios=("circle",), extra=extra,
                       trial_fn=synthetic_trial, ablation=False, mismatch=False, backend="serial", progress=False)
    text = report.read_text()
    assert "Controllers with options" in text and "pregme-fast" in text and "0.05" in text
    rows = json.loads((tmp_path / "table1.json").read_text())
    assert rows[-1]["controller"] == "pregme-fast"
    assert "Fair benchmark" not in text  # no tuned row among the extras: no section


@pytest.mark.slow
def test_the_tuned_rows_fly_at_defaults_and_tuned_in_every_scenario_and_print_no_test_below_n_5(tmp_path):
    from pregme.experiments.fair import SCENARIOS
    from pregme.experiments.reproduce import FAIR_TITLE
    from pregme.experiments.tune_controller import tuned_label

    extra = [(tuned_label("px4"), "px4", {}), (tuned_label("indi"), "indi", {}), "gme-linear"]
    report = reproduce(tmp_path, n_trials=3, quick=True, scenarios=("cart",), extra=extra,
                       trial_fn=synthetic_trial, backend="serial", progress=False)
    text = html.unescape(report.read_text())
    assert FAIR_TITLE in text
    fair = json.loads((tmp_path / "fair.json").read_text())
    rows = {(r["scenario"], r["label"]): r for r in fair["rows"]}
    for scenario in ("cart",):  # px4 is not flown on the cart by the paper: the fair rows add it
        for label in ("px4", "px4 (tuned)", "indi", "indi (tuned)"):
            r = rows[(scenario, label)]
            assert r["trials"] == 3 and r["seeds"] == list(range(3)), (scenario, label)
            assert r["failed"] > 0 or r["ci_low_cm"] <= r["mean_cm"] <= r["ci_high_cm"]
    assert ("cart", "gme-linear") not in rows  # a controller without a tuned row is not a fair row
    assert all(max(r["seeds"]) < 1_000_000 for r in fair["rows"])  # evaluation seeds only
    assert {c["scenario"] for c in fair["vs_default"]} == {"cart"}
    for c in fair["vs_default"] + fair["ranking"]:
        assert 0.0 <= c["p_holm"] <= 1.0 and c["p_holm"] >= c["p"]  # Holm never lowers a p-value
        assert c["sentence"] not in text  # n = 3: the report prints no test (stats.MIN_N)
    assert "Paired tests: n = 3: no interval or test" in text
    assert len(fair["ranking"]) == 1 and set(SCENARIOS) >= {c["scenario"] for c in fair["ranking"]}
    ex = json.loads((tmp_path / "experiments.json").read_text())
    assert "px4 (tuned)" in {r["controller"] for r in ex}  # the tuned rows are in the main tables too


@pytest.mark.slow
def test_reproduce_with_videos_links_one_video_per_scenario(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from pregme.experiments.video import gl_backend

    if gl_backend() is None:
        pytest.skip("no OpenGL backend here (EGL or OSMesa)")
    def one_second(spec):  # serial backend: a local function is fine
        return synthetic_trial(dataclasses.replace(spec, duration_s=1.0))

    report = reproduce(tmp_path, n_trials=1, quick=True, scenarios=("circle",), trial_fn=one_second,
                       ablation=False, mismatch=False,
                       backend="serial", progress=False, videos=True)
    videos = re.findall(r"<video[^>]* src='([^']+)'", report.read_text())
    assert videos == ["videos/circle.mp4"] and (tmp_path / videos[0]).stat().st_size > 1000


def test_ranking_against_the_paper_counts_near_ties_as_agreeing():
    from pregme.experiments.reproduce import same_order

    paper = {"pregme": 2.78, "baseline-3": 2.82, "px4": 6.13}
    names = list(paper)
    assert same_order({"pregme": 1.221, "baseline-3": 1.220, "px4": 3.6}, paper, names)  # a 0.1 % tie
    assert not same_order({"pregme": 1.30, "baseline-3": 1.20, "px4": 3.6}, paper, names)
    assert not same_order({"pregme": 1.2, "baseline-3": 1.25, "px4": 1.0}, paper, names)


def _scored_like_the_runner(spec):
    """A synthetic trial scored as the simulator's runner scores: the scenario's window cut to the flight."""
    from pregme.metrics import compute_metrics
    from pregme.scenarios import load_scenario

    result = synthetic_trial(spec)
    w0, w1 = load_scenario(spec.scenario_name).metrics_window_s
    result.metrics = compute_metrics(result.series, window=(w0, min(w1, spec.duration_s)),
                                     settled_from_s=load_scenario(spec.scenario_name).settled_from_s)
    return result


@pytest.mark.slow
def test_every_caption_names_the_window_this_run_scored(tmp_path):
    # The quick run scores 6 s: circle 5–11 s, setpoint its settled window 8–14 s (the scored window 2–14 s),
    # not the scenarios' full 5–21 s, 2–20 s.
    extra = ["pregme-checked", "indi"]
    report = reproduce(tmp_path, n_trials=1, quick=True, scenarios=("setpoint", "circle"), extra=extra,
                       trial_fn=_scored_like_the_runner, backend="serial", progress=False)
    windows = {r["scenario"]: tuple(r["window_s"]) for r in json.loads((tmp_path / "table1.json").read_text())}
    assert windows == {"setpoint": (2.0, 14.0), "circle": (5.0, 11.0)}
    captions = _captions(report)
    named = 0
    for caption in captions:
        scenario = caption.split(":", 1)[0]
        for a, b in re.findall(r"(\d+(?:\.\d+)?)–(\d+(?:\.\d+)?) s\b", caption):
            assert (float(a), float(b)) == windows[scenario], caption
            named += 1
    assert named >= 4  # the error and raincloud figures of both scenarios say which window they show
    cut = [c for c in captions if "top view" in c]
    assert cut and all("Flight cut at 11 s of the scenario's 21 s" in c for c in cut if c.startswith("circle"))


@pytest.mark.slow
def test_first_screen_counts_failures_and_gives_the_ratios_to_px4(tmp_path):
    failing = ("indi", "indi", {"fail": "diverge"})  # synthetic: odd seeds diverge
    report = reproduce(tmp_path, n_trials=2, quick=True, scenarios=("circle",), extra=[failing],
                       trial_fn=synthetic_trial, ablation=False, mismatch=False, backend="serial", progress=False)
    text = html.unescape(re.sub("<[^>]+>", "", report.read_text().split("<nav>")[0]))
    rows = {r["controller"]: r for r in json.loads((tmp_path / "table1.json").read_text())}
    assert f"{rows['pregme']['ratio_to_px4']:.2f}×" in text and f"{rows['pregme']['paper_ratio_to_px4']:.2f}×" in text
    assert "Trials: 10, each counted once" in text and "1 failed" in text
    assert "indi on circle 1 (tilt limit)" in text  # its measured cause, not the exit status
    assert "vehicle" in text and "seeds 0–1" in text and "MB" in text or "kB" in text


def test_glossary_explains_every_registered_controller(tmp_path):
    from pregme.controllers.registry import CONTROLLERS
    from pregme.experiments.reproduce import glossary_markdown

    text = glossary_markdown(["pregme", "px4", "my-label"])
    text = glossary_markdown(["pregme", "px4", "my-label", "px4 (tuned)", "gme-linear (tuned)"])
    for name in list(CONTROLLERS) + ["my-label", "px4 (tuned)"]:
        assert f"- **{name}** — " in text, name
    line = next(ln for ln in text.splitlines() if ln.startswith("- **px4**"))
    assert "Baseline I" in line and "Flown in this run" in line
    assert "Flown" not in next(ln for ln in text.splitlines() if ln.startswith("- **indi**"))
    tuned = next(ln for ln in text.splitlines() if ln.startswith("- **px4 (tuned)**"))
    assert "pregme tune --controller px4" in tuned and "presets/tuned/px4.json" in tuned
    assert "extended checker" not in tuned
    assert "extended checker" in next(ln for ln in text.splitlines() if ln.startswith("- **gme-linear (tuned)**"))


def test_ties_are_written_as_ties():
    from pregme.experiments.reproduce import differences, ranking_text

    assert ranking_text({"pregme": 1.221, "baseline-3": 1.220, "px4": 3.6}) == "baseline-3 ≈ pregme < px4"
    assert ranking_text({"a": 1.0, "b": 2.0}) == "a < b"
    rows = [{"scenario": "circle", "controller": c, "table_mean_cm": v, "paper_mean_cm": p}
            for c, v, p in (("px4", 3.6, 6.13), ("baseline-2", 2.0, 3.57), ("baseline-3", 1.220, 2.82),
                            ("pregme", 1.221, 2.78))]
    (note,) = [n for n in differences(rows, [], quick=False, n_trials=1) if n.startswith("**circle**")]
    assert "here baseline-3 ≈ pregme < baseline-2 < px4" in note
    assert "except that pregme and baseline-3 (the paper: pregme < baseline-3) tie here" in note
    assert "baseline-3 < pregme" not in note  # never the order and its reverse in one breath
