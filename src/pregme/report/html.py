r"""One self-contained HTML page: a first screen, then sections of text, tables and figures.

Text is given in a small Markdown subset (paragraphs, ``- `` lists, ``### `` sub-headings, pipe
tables with ``\|`` for a literal bar in a cell, ``**bold**``, ```code```, ``[text](#anchor)``
links, and ``+++ Title`` ... ``+++`` lines around a part folded under a ``<details>`` that the
reader opens), converted here so the report needs no extra dependency. Table cells that hold numbers are
right-aligned; a paragraph that starts "How to read this table" is set as a note.

Figures are embedded in the page as PNG data (the default), so ``report.html`` alone can be mailed
or moved and still shows every figure; the PNG files stay beside it for those who want them. With
``embed=False`` they are linked by paths relative to the report's directory instead. Videos are
always linked (they are too large to embed). The token :data:`SIZE_TOKEN` anywhere in the text is
replaced by the written file's size.
"""

from __future__ import annotations

import base64
import html
import os
import re
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class FigureRef:
    """A figure file (absolute or relative to the report) and its caption."""

    path: Path
    caption: str
    wide: bool = False  # drawn at the page's full width (dense multi-panel figures)


@dataclass
class Section:
    """A report section: a heading, Markdown-subset text, figures and videos, in that order."""

    title: str
    text: str = ""
    figures: list[FigureRef] = field(default_factory=list)
    videos: list[FigureRef] = field(default_factory=list)
    folded: bool = False  # figures (and a long text) inside a closed <details>: the page stays short


#: Replaced, wherever it appears in the text, by the size of the written report ("2.3 MB").
SIZE_TOKEN = "@@REPORT_SIZE@@"


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1300px; margin: 0.8em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; margin: 0.2em 0 0.3em; border-bottom: 2px solid #1f77b4; }
h2 { margin-top: 2em; border-bottom: 1px solid #ccc; } h3 { margin: 1.2em 0 0.3em; font-size: 1.05em; }
.run { font-size: 0.9em; color: #444; margin: 0.3em 0; }
.summary { background: #f5f8fb; border: 1px solid #cdd9e5; border-radius: 4px; padding: 0.2em 1em;
           margin: 0.5em 0; }
.summary p { margin: 0.45em 0; } .summary table { margin: 0.4em 0; }
div.table { overflow-x: auto; } table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 3px 7px; text-align: left; } td.num { text-align: right; }
th { background: #f0f4f8; }
p.how { font-size: 0.85em; color: #444; max-width: 1150px; }
figure { display: inline-block; margin: 0.6em; vertical-align: top; max-width: 620px; }
figure.wide { display: block; max-width: 100%; }
figure img, figure video { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
code { background: #f4f4f4; padding: 0 3px; }
nav { font-size: 0.92em; margin: 0.4em 0; } nav a { margin-right: 1.1em; white-space: nowrap; }
"""


def _inline(text: str) -> str:
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\[([^\]]+)\]\((#[A-Za-z0-9_-]+)\)", r"<a href='\2'>\1</a>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)


_NUMBER = r"(?:[-+−]?\d[\d.]*|—)"
_NUMERIC = re.compile(rf"{_NUMBER}(?: ?[±/] ?{_NUMBER})*(?: ?(?:%|×|\(\d+\)))?")


def _cell(text: str) -> str:
    """A table cell: numbers right-aligned (so digits line up), words left-aligned."""
    cls = " class='num'" if _NUMERIC.fullmatch(text.strip()) else ""
    return f"<td{cls}>{_inline(text)}</td>"


def markdown_to_html(text: str) -> str:
    """Convert the Markdown subset described in the module docstring to HTML."""
    blocks: list[str] = []
    lines = text.strip("\n").splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].rstrip()
        if not line.strip():
            i += 1
            continue
        if line.startswith("+++"):  # a folded part: closed until the reader opens it
            title = line[3:].strip()
            blocks.append(f"<details><summary>{_inline(title)}</summary>" if title else "</details>")
            i += 1
        elif line.startswith("### "):
            blocks.append(f"<h3 id='{anchor(line[4:])}'>{_inline(line[4:])}</h3>")
            i += 1
        elif line.lstrip().startswith("|"):
            rows = []
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                cells = re.split(r"(?<!\\)\|", lines[i].strip().removeprefix("|").removesuffix("|"))
                rows.append([c.strip().replace("\\|", "|") for c in cells])
                i += 1
            body = [r for r in rows if not all(re.fullmatch(r":?-+:?", c) for c in r)]
            head, rest = body[0], body[1:]
            cells = "".join(f"<th>{_inline(c)}</th>" for c in head)
            trs = "".join("<tr>" + "".join(_cell(c) for c in r) + "</tr>" for r in rest)
            blocks.append(f"<div class='table'><table><thead><tr>{cells}</tr></thead><tbody>{trs}</tbody>"
                          "</table></div>")
        elif line.lstrip().startswith("- "):
            items = []
            while i < len(lines) and lines[i].lstrip().startswith("- "):
                items.append(f"<li>{_inline(lines[i].lstrip()[2:])}</li>")
                i += 1
            blocks.append("<ul>" + "".join(items) + "</ul>")
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not lines[i].lstrip().startswith(("|", "- ", "### ", "+++")):
                para.append(lines[i].strip())
                i += 1
            text = " ".join(para)
            cls = " class='how'" if text.startswith("How to read this table") else ""
            blocks.append(f"<p{cls}>{_inline(text)}</p>")
    return "\n".join(blocks)


def anchor(title: str) -> str:
    """The id of a heading with this title (a link to it is ``#`` + anchor)."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


def _existing(path: Path, root: Path, section: str) -> Path:
    target = path if path.is_absolute() else root / path
    if not target.is_file():
        raise FileNotFoundError(f"file {target} named in section {section!r} does not exist")
    return target


def _relative(path: Path, root: Path, section: str) -> str:
    """``path`` relative to the report's directory, HTML-escaped; it must exist."""
    target = _existing(path, root, section)
    return html.escape(Path(os.path.relpath(target, root)).as_posix(), quote=True)


def _image_src(path: Path, root: Path, section: str, embed: bool) -> str:
    if not embed:
        return _relative(path, root, section)
    data = base64.b64encode(_existing(path, root, section).read_bytes()).decode("ascii")
    return f"data:image/png;base64,{data}"


def human_size(n_bytes: int) -> str:
    """``n_bytes`` as a short size: "840 kB", "2.3 MB"."""
    if n_bytes < 1_000_000:
        return f"{max(n_bytes, 1) / 1000:.0f} kB"
    return f"{n_bytes / 1_000_000:.1f} MB"


def write_report(path: str | os.PathLike, title: str, sections: list[Section], intro: str = "",
                 summary: str = "", *, embed: bool = True) -> Path:
    """Write the HTML report to ``path``.

    The first screen holds ``title``, ``intro`` (the run line), ``summary`` (the headline, in a
    box) and the links to every section; then the sections follow. ``embed``: figures inside the
    page (default) or linked relative to its directory.

    Raises
    ------
    FileNotFoundError
        If a figure a section names does not exist (a report never shows a missing file).
    """
    path = Path(path)
    root = path.parent
    root.mkdir(parents=True, exist_ok=True)
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             f"<style>{_STYLE}</style></head><body>", f"<h1>{html.escape(title)}</h1>"]
    if intro:
        parts.append(f"<div class='run'>{markdown_to_html(intro)}</div>")
    if summary:
        parts.append(f"<div class='summary' id='summary'>{markdown_to_html(summary)}</div>")
    parts.append("<nav>Sections: " + " ".join(f"<a href='#{anchor(s.title)}'>{html.escape(s.title)}</a>"
                                             for s in sections) + "</nav>")
    for s in sections:
        parts.append(f"<h2 id='{anchor(s.title)}'>{html.escape(s.title)}</h2>")
        if s.folded and not s.figures and s.text:
            parts.append(f"<details><summary>Show</summary>{markdown_to_html(s.text)}</details>")
        elif s.text:
            parts.append(markdown_to_html(s.text))
        if s.folded and s.figures:
            parts.append(f"<details><summary>{len(s.figures)} figure{'s' if len(s.figures) > 1 else ''}"
                         "</summary>")
        for fig in s.figures:
            src = _image_src(fig.path, root, s.title, embed)
            img = f"<img src='{src}' alt='{html.escape(fig.caption, quote=True)}'>"
            if not embed:
                img = f"<a href='{src}'>{img}</a>"
            cls = " class='wide'" if fig.wide else ""
            parts.append(f"<figure{cls}>{img}"
                         f"<figcaption>{_inline(fig.caption)}</figcaption></figure>")
        if s.folded and s.figures:
            parts.append("</details>")
        for vid in s.videos:
            rel = _relative(vid.path, root, s.title)
            parts.append(f"<figure><video controls preload='metadata' src='{rel}'></video>"
                         f"<figcaption>{_inline(vid.caption)} (<a href='{rel}'>file</a>, beside the report)"
                         f"</figcaption></figure>")
    parts.append("</body></html>")
    page = "\n".join(parts)
    size = ""
    for _ in range(3):  # the size's own digits change the size a little: settle it
        size = human_size(len(page.replace(SIZE_TOKEN, size).encode("utf-8")))
    path.write_text(page.replace(SIZE_TOKEN, size), encoding="utf-8")
    return path
