r"""One self-contained HTML page: sections of text, tables and figures, with relative links.

Text is given in a small Markdown subset (paragraphs, ``- `` lists, pipe tables with ``\|`` for
a literal bar in a cell, ``**bold**``, ```code```), converted here so the report needs no extra dependency. Figures are linked by
paths relative to the report's directory, so the whole output folder can be moved or served.
"""

from __future__ import annotations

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


@dataclass
class Section:
    """A report section: a heading, Markdown-subset text, figures and videos, in that order."""

    title: str
    text: str = ""
    figures: list[FigureRef] = field(default_factory=list)
    videos: list[FigureRef] = field(default_factory=list)


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #1f77b4; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 3px 7px; text-align: right; }
th { background: #f0f4f8; } td:first-child, td:nth-child(2) { text-align: left; }
figure { display: inline-block; margin: 0.8em; vertical-align: top; max-width: 540px; }
figure img, figure video { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
code { background: #f4f4f4; padding: 0 3px; } nav a { margin-right: 1em; }
"""


def _inline(text: str) -> str:
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)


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
        if line.lstrip().startswith("|"):
            rows = []
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                cells = re.split(r"(?<!\\)\|", lines[i].strip().removeprefix("|").removesuffix("|"))
                rows.append([c.strip().replace("\\|", "|") for c in cells])
                i += 1
            body = [r for r in rows if not all(re.fullmatch(r":?-+:?", c) for c in r)]
            head, rest = body[0], body[1:]
            cells = "".join(f"<th>{_inline(c)}</th>" for c in head)
            trs = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in rest)
            blocks.append(f"<table><thead><tr>{cells}</tr></thead><tbody>{trs}</tbody></table>")
        elif line.lstrip().startswith("- "):
            items = []
            while i < len(lines) and lines[i].lstrip().startswith("- "):
                items.append(f"<li>{_inline(lines[i].lstrip()[2:])}</li>")
                i += 1
            blocks.append("<ul>" + "".join(items) + "</ul>")
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not lines[i].lstrip().startswith(("|", "- ")):
                para.append(lines[i].strip())
                i += 1
            blocks.append(f"<p>{_inline(' '.join(para))}</p>")
    return "\n".join(blocks)


def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


def _relative(path: Path, root: Path, section: str) -> str:
    """``path`` relative to the report's directory, HTML-escaped; it must exist."""
    target = path if path.is_absolute() else root / path
    if not target.is_file():
        raise FileNotFoundError(f"file {target} named in section {section!r} does not exist")
    return html.escape(Path(os.path.relpath(target, root)).as_posix(), quote=True)


def write_report(path: str | os.PathLike, title: str, sections: list[Section], intro: str = "") -> Path:
    """Write the HTML report to ``path``; figure links are made relative to its directory.

    Raises
    ------
    FileNotFoundError
        If a figure a section names does not exist (a report never links a missing file).
    """
    path = Path(path)
    root = path.parent
    root.mkdir(parents=True, exist_ok=True)
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             f"<style>{_STYLE}</style></head><body>", f"<h1>{html.escape(title)}</h1>"]
    parts.append("<nav>" + "".join(f"<a href='#{_anchor(s.title)}'>{html.escape(s.title)}</a>"
                                   for s in sections) + "</nav>")
    if intro:
        parts.append(markdown_to_html(intro))
    for s in sections:
        parts.append(f"<h2 id='{_anchor(s.title)}'>{html.escape(s.title)}</h2>")
        if s.text:
            parts.append(markdown_to_html(s.text))
        for fig in s.figures:
            rel = _relative(fig.path, root, s.title)
            parts.append(f"<figure><a href='{rel}'><img src='{rel}' alt='{html.escape(fig.caption, quote=True)}'>"
                         f"</a><figcaption>{_inline(fig.caption)}</figcaption></figure>")
        for vid in s.videos:
            rel = _relative(vid.path, root, s.title)
            parts.append(f"<figure><video controls preload='metadata' src='{rel}'></video>"
                         f"<figcaption>{_inline(vid.caption)} (<a href='{rel}'>file</a>)</figcaption></figure>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
