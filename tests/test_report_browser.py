"""The report of a small real sweep, opened in headless Chromium as a new reader meets it (1400 × 900).

Needs a Chromium-family browser (Debian: ``apt-get install chromium``; ``.ci/run`` installs it);
without one these tests skip and say why. The sweep is real but small: setpoint only, the paper's
four controllers and pregme-checked, one trial each, the quick flight (14 s: setpoint flies its settled
window).
"""

from __future__ import annotations

import html
import json
import re
import shutil
import struct

import pytest

from headless_browser import find_browser, open_page

WIDTH, HEIGHT = 1400, 900

pytestmark = pytest.mark.skipif(find_browser() is None,
                                reason="no Chromium-family browser on PATH (Debian: apt-get install chromium)")

#: Where each string first appears on the page (its rectangle) and what every image loaded.
PROBE = """
(() => {
  const find = (needle) => {
    const walk = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
    for (let n = walk.nextNode(); n; n = walk.nextNode()) {
      const i = n.textContent.indexOf(needle);
      if (i >= 0) {
        const r = document.createRange(); r.setStart(n, i); r.setEnd(n, i + needle.length);
        const b = r.getBoundingClientRect();
        return {top: b.top, bottom: b.bottom, left: b.left, right: b.right};
      }
    }
    return null;
  };
  return {
    found: Object.fromEntries(NEEDLES.map(s => [s, find(s)])),
    images: [...document.images].map(i => ({w: i.naturalWidth, complete: i.complete})),
    scrollWidth: document.documentElement.scrollWidth,
    links: [...document.querySelectorAll("a[href^='#']")].map(a => a.getAttribute('href').slice(1)),
    ids: [...document.querySelectorAll('[id]')].map(e => e.id),
  };
})()
"""


def _visit(page, needles):
    probe = PROBE.replace("NEEDLES", json.dumps(list(needles)))
    return open_page(page, probe, width=WIDTH, height=HEIGHT)


def _headline_numbers(page) -> list[str]:
    rows = {r["controller"]: r for r in json.loads((page.parent / "table1.json").read_text())}
    pregme = rows["pregme"]
    return [f"{pregme['ratio_to_px4']:.2f}×", f"{pregme['paper_ratio_to_px4']:.2f}×"]


def _png_size(data: bytes) -> tuple[int, int]:
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    return struct.unpack(">II", data[16:24])


def test_report_of_a_real_sweep_reads_right_in_chromium(tmp_path):
    # One test, one sweep (pytest-xdist would fly a shared fixture once per worker).
    from pregme.experiments.reproduce import reproduce

    report = reproduce(tmp_path / "run", n_trials=1, quick=True, scenarios=("setpoint",),
                       extra=("pregme-checked",), workers=2, progress=False,
                       mismatch=False)  # its 96 flights: tests/test_ablation.py draws that section on synthetic ones
    _first_screen_shows_what_ran_the_headline_numbers_failures_and_links(report, tmp_path)
    _every_image_loads_and_the_console_stays_clean(report)
    _the_report_file_alone_shows_every_figure(report, tmp_path)
    _captions_name_the_window_the_runner_scored(report)
    _the_findings_are_above_the_fold_and_the_page_is_at_most_20_screens(report)


#: A laptop's screen: the report's default must read in about 20 of them, details folded.
LAPTOP = (1366, 900)
MAX_SCREENS = 20


def _the_findings_are_above_the_fold_and_the_page_is_at_most_20_screens(report):
    ours, paper = _headline_numbers(report)
    findings = ["Result.", ours, paper, "Trials:", "failed", "did not settle", "Ablation", "Paper preset's observers",
                "0.067 rad/s", "Quick run"]
    probe = PROBE.replace("NEEDLES", json.dumps(findings)).replace(
        "scrollWidth: document.documentElement.scrollWidth,",
        "scrollWidth: document.documentElement.scrollWidth, height: document.documentElement.scrollHeight,")
    visit = open_page(report, probe, width=LAPTOP[0], height=LAPTOP[1])
    for needle in findings:
        box = visit.probe["found"][needle]
        assert box is not None, f"{needle!r} is not on the page"
        assert box["bottom"] <= LAPTOP[1], f"{needle!r} is below the fold at {LAPTOP}: {box}"
    assert visit.probe["height"] <= MAX_SCREENS * LAPTOP[1], \
        f"the page is {visit.probe['height'] / LAPTOP[1]:.1f} screens at {LAPTOP[0]} px"


def _captions_name_the_window_the_runner_scored(report):
    (window,) = {tuple(r["window_s"]) for r in json.loads((report.parent / "table1.json").read_text())}
    assert window == (2.0, 14.0)  # setpoint's 2–20 s, cut to the quick flight's 14 s by the runner itself
    captions = [html.unescape(re.sub("<[^>]+>", "", c))
                for c in re.findall(r"<figcaption>(.*?)</figcaption>", report.read_text())]
    named = [(float(a), float(b)) for c in captions for a, b in re.findall(r"(\d+(?:\.\d+)?)–(\d+(?:\.\d+)?) s\b", c)]
    assert named and set(named) == {window}


def _first_screen_shows_what_ran_the_headline_numbers_failures_and_links(report, tmp_path):
    ours, paper = _headline_numbers(report)
    needles = ["Run", "setpoint", "vehicle paper", "1 trial per pair", ours, paper, "Trials:",
               "where we differ from the paper", "Table I", "glossary"]
    visit = _visit(report, needles)
    (tmp_path / "first-screen.png").write_bytes(visit.screenshot_png)
    assert _png_size(visit.screenshot_png) == (WIDTH, HEIGHT)
    for needle in needles:
        box = visit.probe["found"][needle]
        assert box is not None, f"{needle!r} is not on the page"
        assert 0 <= box["top"] and box["bottom"] <= HEIGHT and box["right"] <= WIDTH, \
            f"{needle!r} is not on the first screen: {box}"
    assert visit.probe["scrollWidth"] <= WIDTH  # nothing makes the reader scroll sideways
    missing = set(visit.probe["links"]) - set(visit.probe["ids"])
    assert not missing, f"links to no section: {missing}"
    assert visit.errors == []


def _every_image_loads_and_the_console_stays_clean(report):
    visit = _visit(report, [])
    images = visit.probe["images"]
    drawn = list((report.parent / "figures").glob("*.png"))
    assert len(images) == len(drawn) > 0
    assert all(i["complete"] and i["w"] > 0 for i in images), images
    assert visit.errors == []


def _the_report_file_alone_shows_every_figure(report, tmp_path):
    alone = tmp_path / "mailed"
    alone.mkdir()
    shutil.copy(report, alone / "report.html")
    assert sorted(p.name for p in alone.iterdir()) == ["report.html"]  # no figures/ beside it
    visit = _visit(alone / "report.html", [])
    images = visit.probe["images"]
    assert images and all(i["w"] > 0 for i in images), images
    assert visit.errors == []  # no failed load of anything the file points to
