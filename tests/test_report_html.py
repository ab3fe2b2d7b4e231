"""The HTML report: Markdown subset, embedded or linked figures, its own size, no missing file."""

from __future__ import annotations

import base64
import re

import pytest

from pregme.report.html import SIZE_TOKEN, FigureRef, Section, human_size, markdown_to_html, write_report


def test_markdown_tables_lists_and_paragraphs():
    out = markdown_to_html("Intro **bold** and `code`.\n\n| a | b |\n|---|---|\n| 1 | <2> |\n\n- one\n- two\n")
    assert "<p>Intro <strong>bold</strong> and <code>code</code>.</p>" in out
    assert "<thead><tr><th>a</th><th>b</th></tr></thead>" in out
    assert "<td class='num'>1</td><td>&lt;2&gt;</td>" in out  # escaped, not markup; numbers right-aligned
    assert "<ul><li>one</li><li>two</li></ul>" in out
    assert "---" not in out


def test_report_links_figures_relative_to_itself_when_asked(tmp_path):
    fig = tmp_path / "figures" / "a.png"
    fig.parent.mkdir()
    fig.write_bytes(b"png")
    page = write_report(tmp_path / "report.html", "T", [Section("S one", "text", [FigureRef(fig, "cap")])],
                        embed=False)
    text = page.read_text()
    assert re.findall(r"<img src='([^']+)'", text) == ["figures/a.png"]
    assert "href='#s-one'" in text and "id='s-one'" in text


def test_report_embeds_its_figures_and_states_its_own_size(tmp_path):
    fig = tmp_path / "figures" / "a.png"
    fig.parent.mkdir()
    fig.write_bytes(b"\x89PNG fake bytes" * 5000)
    page = write_report(tmp_path / "report.html", "T", [Section("S", "", [FigureRef(fig, "cap", wide=True)])],
                        intro=f"This file: {SIZE_TOKEN}.", summary="**Result.** something")
    text = page.read_text()
    (src,) = re.findall(r"<img src='([^']+)'", text)
    assert base64.b64decode(src.removeprefix("data:image/png;base64,")) == fig.read_bytes()
    assert f"This file: {human_size(page.stat().st_size)}." in text and SIZE_TOKEN not in text
    assert "<figure class='wide'>" in text
    assert text.index("id='summary'") < text.index("<nav>") < text.index("<h2")  # the headline comes first


def test_human_sizes():
    assert human_size(840_123) == "840 kB" and human_size(2_345_678) == "2.3 MB"


def test_markdown_sub_headings_and_section_links():
    out = markdown_to_html("### Table I, setpoint\ntext with [a link](#table-i) and **bold**")
    assert "<h3 id='table-i-setpoint'>Table I, setpoint</h3>" in out
    assert "<a href='#table-i'>a link</a>" in out


def test_report_refuses_to_link_a_missing_figure(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.png"):
        write_report(tmp_path / "r.html", "T", [Section("S", "", [FigureRef(tmp_path / "missing.png", "c")])])


def test_an_escaped_bar_stays_inside_its_table_cell():
    out = markdown_to_html("| a | b |\n|---|---|\n| x \\| y | 2 |\n")
    assert "<td>x | y</td><td class='num'>2</td>" in out
