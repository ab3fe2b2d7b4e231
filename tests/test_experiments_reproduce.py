"""`pregme reproduce` / `pregme table` end to end on synthetic trials (fast, no simulator)."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest

from pregme.cli import main
from pregme.experiments.reproduce import reproduce
from pregme.experiments.synthetic import synthetic_trial


def _links(page: Path) -> list[str]:
    return re.findall(r"(?:src|href)='([^'#]+)'", page.read_text())


def test_reproduce_writes_a_report_that_links_every_figure(tmp_path):
    report = reproduce(tmp_path, n_trials=2, quick=True, scenarios=("setpoint", "staff"),
                       trial_fn=synthetic_trial, backend="serial", progress=False)
    links = _links(report)
    assert links, "the report shows no figure"
    for link in links:
        assert (tmp_path / link).is_file(), link
    drawn = {p.relative_to(tmp_path).as_posix() for p in (tmp_path / "figures").glob("*.png")}
    assert drawn == set(links)  # every figure drawn is in the report, and nothing else
    kinds = {Path(p).stem.split("-", 1)[1] for p in drawn}
    assert kinds == {"top", "3d", "error", "joints", "raincloud", "eso"}
    text = report.read_text()
    assert "Where our results differ from the paper" in text and "Quick run" in text
    rows = json.loads((tmp_path / "table1.json").read_text())
    # The paper's four, then the ablation rows of our departures from its literal reading.
    assert [r["controller"] for r in rows] == ["px4", "baseline-2", "baseline-3", "pregme",
                                               "pregme~commanded-input", "pregme~fixed-c"]
    assert "row <code>pregme~commanded-input</code>" in text and "row <code>pregme~fixed-c</code>" in text
    assert "Measured on setpoint: pregme: 0/2 failed" in text
    assert rows[3]["paper_mean_cm"] == 2.35
    assert (tmp_path / "experiments.md").read_text().count("| staff |") == 3


def test_reproduce_into_a_relative_folder_links_its_figures(tmp_path, monkeypatch):
    # The README's main command writes to the default, relative results/reproduce-quick.
    monkeypatch.chdir(tmp_path)
    report = reproduce("results/quick", n_trials=1, quick=True, scenarios=("circle",),
                       trial_fn=synthetic_trial, backend="serial", progress=False)
    links = _links(report)
    assert links
    for link in links:
        assert (tmp_path / "results" / "quick" / link).is_file(), link


def test_cli_reproduce_and_table_on_synthetic_trials(tmp_path, capsys):
    assert main(["reproduce", "--synthetic", "--quick", "--scenarios", "circle", "--backend", "serial",
                 "--no-progress", "--extra", "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "report.html").is_file()
    assert main(["table", "--synthetic", "--trials", "1", "--duration", "1", "--backend", "serial",
                 "--no-progress", "--extra", "--out", str(tmp_path / "t")]) == 0
    out = capsys.readouterr().out
    assert "| figure8 | PreGME |" in out and (tmp_path / "t" / "table1.csv").is_file()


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
    extra = [("pregme-search", "pregme", {"position": {"eps": [0.05] * 3}})]
    report = reproduce(tmp_path, n_trials=1, quick=True, scenarios=("circle",), extra=extra,
                       trial_fn=synthetic_trial, backend="serial", progress=False)
    text = report.read_text()
    assert "Controllers with options" in text and "pregme-search" in text and "0.05" in text
    rows = json.loads((tmp_path / "table1.json").read_text())
    assert rows[-1]["controller"] == "pregme-search"


def test_reproduce_with_videos_links_one_video_per_scenario(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from pregme.experiments.video import gl_backend

    if gl_backend() is None:
        pytest.skip("no OpenGL backend here (EGL or OSMesa)")
    def one_second(spec):  # serial backend: a local function is fine
        return synthetic_trial(dataclasses.replace(spec, duration_s=1.0))

    report = reproduce(tmp_path, n_trials=1, quick=True, scenarios=("circle",), trial_fn=one_second,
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
