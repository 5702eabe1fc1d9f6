"""One self-contained HTML page from a report's markdown: headings, paragraphs and pipe
tables turned into HTML, image lines dropped, and the figures embedded as base64 PNG (the
cycle and shaping reports' ``report.html``)."""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable

__all__ = ["markdown_page"]

_STYLE = ("body{font-family:sans-serif;max-width:1300px;margin:auto;padding:1em}table{border-collapse:collapse;"
          "font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px}th{background:#eee}img{max-width:100%}")


def _table(lines: list[str]) -> str:
    esc = html.escape
    rows = [ln.strip("|").split("|") for ln in lines if not ln.startswith("|---")]
    out = "<table><tr>" + "".join(f"<th>{esc(c.strip())}</th>" for c in rows[0]) + "</tr>"
    out += "".join("<tr>" + "".join(f"<td>{esc(c.strip().strip('*'))}</td>" for c in r) + "</tr>" for r in rows[1:])
    return out + "</table>"


def _body(markdown: str) -> list[str]:
    esc = html.escape
    parts: list[str] = []
    block: list[str] = []
    for line in markdown.splitlines():
        if line.startswith("|"):
            block.append(line)
            continue
        if block:
            parts.append(_table(block))
            block = []
        if line.startswith("# "):
            parts.append(f"<h1>{esc(line[2:])}</h1>")
        elif line.startswith("## "):
            parts.append(f"<h2>{esc(line[3:])}</h2>")
        elif line.startswith("!["):
            continue
        elif line:
            parts.append(f"<p>{esc(line.replace('**', ''))}</p>")
    if block:
        parts.append(_table(block))
    return parts


def markdown_page(title: str, markdown: str, figures: Iterable[tuple[str, bytes]]) -> str:
    """The HTML page of ``markdown`` titled ``title``, with ``figures`` ((caption, PNG bytes)
    pairs, in order) embedded after the text."""
    esc = html.escape
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{esc(title)}</title>",
             f"<style>{_STYLE}</style></head><body>", *_body(markdown)]
    for caption, png in figures:
        data = base64.b64encode(png).decode("ascii")
        parts.append(f"<figure><img alt='{esc(caption)}' src='data:image/png;base64,{data}'><figcaption>{esc(caption)}"
                     "</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
