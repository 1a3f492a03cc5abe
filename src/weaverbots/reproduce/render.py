"""The report's blocks rendered: Markdown, and a standalone HTML page with the figures embedded."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from .figures import FIGURES

def _md_cell(x) -> str:
    return str(x).replace("|", "\\|").replace("\n", " ")


def render_md(blocks, vector: bool = True) -> str:
    out = []
    for b in blocks:
        if b[0] in ("h1", "h2", "h3"):
            out += ["#" * int(b[0][1]) + " " + b[1], ""]
        elif b[0] == "p":
            out += [b[1], ""]
        elif b[0] == "table":
            out.append("| " + " | ".join(map(_md_cell, b[1])) + " |")
            out.append("|" + "---|" * len(b[1]))
            out += ["| " + " | ".join(map(_md_cell, r)) + " |" for r in b[2]]
            out.append("")
        elif b[0] == "fig":
            stem, cap = FIGURES[b[1]]
            out += [f"![{cap}]({stem}.png)", "", f"*{cap}*" + (f" (vector: [{stem}.svg]({stem}.svg))" if vector
                                                                else ""), ""]
    return "\n".join(out)


def _inline(text: str) -> str:
    """Markdown's ``**bold**`` and ```code``` in escaped HTML."""
    import re

    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", t)


def render_html(blocks, out: Path) -> str:
    body = []
    for b in blocks:
        if b[0] in ("h1", "h2", "h3"):
            body.append(f"<{b[0]}>{_inline(b[1])}</{b[0]}>")
        elif b[0] == "p":
            t = b[1]
            body.append(f"<blockquote>{_inline(t[2:])}</blockquote>" if t.startswith("> ") else f"<p>{_inline(t)}</p>")
        elif b[0] == "table":
            head = "".join(f"<th>{_inline(h)}</th>" for h in b[1])
            rows = "".join("<tr>" + "".join(f"<td>{_inline(str(c))}</td>" for c in r) + "</tr>" for r in b[2])
            body.append(f"<table><tr>{head}</tr>{rows}</table>")
        elif b[0] == "fig":
            stem, cap = FIGURES[b[1]]
            data = base64.b64encode((out / f"{stem}.png").read_bytes()).decode()
            body.append(f"<figure><img alt='{html.escape(cap)}' src='data:image/png;base64,{data}'>"
                        f"<figcaption>{html.escape(cap)}</figcaption></figure>")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>weaverbots: reproduction report</title>
<style>
body{{font-family:system-ui,sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}}
table{{border-collapse:collapse;width:100%;margin:1em 0}}td,th{{border:1px solid #ccc;padding:.3em .45em;vertical-align:top;text-align:left;font-size:.9em}}
blockquote{{color:#444;border-left:3px solid #ccc;margin:.5em 0;padding-left:.8em}}
figure{{margin:1.5em 0}}img{{max-width:100%;border:1px solid #eee}}figcaption{{font-size:.9em;color:#555}}
</style></head><body>
{chr(10).join(body)}
</body></html>
"""
