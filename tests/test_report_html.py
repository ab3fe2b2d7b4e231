"""The HTML report: Markdown subset, relative figure links, no link to a missing file."""

from __future__ import annotations

import re

import pytest

from pregme.report.html import FigureRef, Section, markdown_to_html, write_report


def test_markdown_tables_lists_and_paragraphs():
    out = markdown_to_html("Intro **bold** and `code`.\n\n| a | b |\n|---|---|\n| 1 | <2> |\n\n- one\n- two\n")
    assert "<p>Intro <strong>bold</strong> and <code>code</code>.</p>" in out
    assert "<thead><tr><th>a</th><th>b</th></tr></thead>" in out
    assert "<td>1</td><td>&lt;2&gt;</td>" in out  # escaped, not markup
    assert "<ul><li>one</li><li>two</li></ul>" in out
    assert "---" not in out


def test_report_links_figures_relative_to_itself(tmp_path):
    fig = tmp_path / "figures" / "a.png"
    fig.parent.mkdir()
    fig.write_bytes(b"png")
    page = write_report(tmp_path / "report.html", "T", [Section("S one", "text", [FigureRef(fig, "cap")])])
    text = page.read_text()
    assert re.findall(r"<img src='([^']+)'", text) == ["figures/a.png"]
    assert "href='#s-one'" in text and "id='s-one'" in text


def test_report_refuses_to_link_a_missing_figure(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.png"):
        write_report(tmp_path / "r.html", "T", [Section("S", "", [FigureRef(tmp_path / "missing.png", "c")])])


def test_an_escaped_bar_stays_inside_its_table_cell():
    out = markdown_to_html("| a | b |\n|---|---|\n| x \\| y | 2 |\n")
    assert "<td>x | y</td><td>2</td>" in out
