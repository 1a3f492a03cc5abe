"""The reproduction report: ``report.md`` and a standalone ``report.html``."""

from __future__ import annotations

import base64
import html
import platform
from datetime import datetime, timezone
from pathlib import Path

from .. import __version__
from .._io import atomic_write_text
from ..scenarios import load_scenario

#: Figure id -> (file stem, caption).
FIGURES = {
    "fig4": ("fig04_leaf2", "Fig. 4: leaf2 (14 hard, 1 soft), random vs local vs exploring"),
    "fig10": ("fig10_s1", "Fig. 10: scenario 1, 3 levels, 8:1"),
    "fig11": ("fig11_s2", "Fig. 11: scenario 2, 4 levels, 8:1"),
    "fig12": ("fig12_s3", "Fig. 12: scenario 3, 7 levels, 18:1"),
    "fig13": ("fig13_s4", "Fig. 13: scenario 4, many best objects"),
    "fig14": ("fig14_alpha", "Fig. 14: rvb's advantage against alpha"),
    "fig15": ("fig15_ke_base", "Fig. 15: rvb's completion rate against KeBase"),
    "layout": ("layout_study", "Layout study: leaf, shuffled, one fixed random order"),
    "variants": ("variant_study", "Variant study: reset_wait and rvb_on_equal"),
}
#: Which figure shows each claim's evidence.
CLAIM_FIGURE = {
    "fig4": "fig4", "exploring-falls": "fig12", "rvb-near-highest": "fig10", "rvb-fewer-robots": "fig11",
    "rvb-smaller-spread": "fig10", "rvb-less-time": "fig10", "s4-rate": "fig13", "s4-more-time": "fig13",
    "s4-more-robots": "fig13", "alpha-small": "fig14", "alpha-optimum": "fig14", "ke-s3": "fig15",
    "ke-s4": "fig15", "layout": "layout",
}


def draw_figures(df, out: Path, plan) -> dict:
    from ..plotting import figures as F

    made = {}
    made["fig4"] = F.save(F.fig4(df), out, FIGURES["fig4"][0])
    for fid, s in (("fig10", "s1"), ("fig11", "s2"), ("fig12", "s3"), ("fig13", "s4")):
        title = f"{FIGURES[fid][1].split(':')[0]}: {load_scenario(s).title} ({s})"
        made[fid] = F.save(F.fig_scenario(df, s, title), out, FIGURES[fid][0])
    made["fig14"] = F.save(F.fig14(df, plan.sensitivity_robots), out, FIGURES["fig14"][0])
    made["fig15"] = F.save(F.fig15(df, plan.sensitivity_robots), out, FIGURES["fig15"][0])
    made["layout"] = F.save(F.fig_layout(df), out, FIGURES["layout"][0])
    made["variants"] = F.save(F.fig_variants(df), out, FIGURES["variants"][0])
    return made


def _run_facts(result, plan, trials, seed, quick, sim_time) -> list[tuple[str, str]]:
    df = result.results
    engines = ", ".join(sorted(set(df.engine)))
    return [
        ("weaverbots version", __version__),
        ("engine", engines),
        ("trials per point", str(trials)),
        ("points", f"{len(df)} ({result.computed} computed now, {result.reused} reused from the store)"),
        ("trials in all", f"{int(df.trials.sum()):,}"),
        ("root seed", str(seed)),
        ("plan", "quick (a smoke test, not a result)" if quick else "full"),
        ("robots", f"{plan.robots[0]}..{plan.robots[-1]} ({len(plan.robots)} counts)"),
        ("alpha and KeBase studies at", f"{plan.sensitivity_robots} robots"),
        ("alphas", ", ".join(f"{a:g}" for a in plan.alphas)),
        ("KeBase values", ", ".join(f"{k:g}" for k in plan.ke_bases)),
        ("defaults", "n0=3, capacity=3, S/F/W/B=2/3/150/3, release every 10, time limit 600, "
                     "alpha=1, KeBase=180, layout leaf, reset_wait=false, rvb_on_equal=false"),
        ("wall time", f"{result.wall_time:.1f} s (simulation {sim_time:.1f} s; plotting and report the rest)"),
        ("machine", f"{platform.machine()}, Python {platform.python_version()}"),
        ("written", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")),
    ]


INTRO = (
    "This report regenerates the figures of Phan & Russell's relative-value-based randomness "
    "paper from this implementation of MODEL.md and checks each of the paper's claims "
    "(MODEL.md section 8) against the numbers measured here. The paper's equations and figures "
    "were lost from its text, so the model is a reconstruction; where a claim does not hold, "
    "that is reported as it came out, not tuned away."
)


def _summary(verdicts) -> str:
    from collections import Counter

    c = Counter(v.verdict for v in verdicts)
    return ", ".join(f"{c[k]} {k}" for k in ("holds", "partly holds", "does not hold"))


def write_reports(result, plan, *, trials, seed, quick, sim_time) -> None:
    facts = _run_facts(result, plan, trials, seed, quick, sim_time)
    out = result.out
    md = ["# weaverbots: reproduction of the paper's study", "", INTRO, "",
          f"**Verdicts:** {_summary(result.verdicts)}.", ""]
    if quick:
        md += ["> Quick plan: few trials and points. The verdicts below are a smoke test, not findings.", ""]
    md += ["## Claims", "", "| # | figure | the paper says | measured here | verdict |", "|---|---|---|---|---|"]
    for i, v in enumerate(result.verdicts, 1):
        md.append(f"| {i} | {v.figure} | {v.statement} | {v.measured} | **{v.verdict}**: {v.explanation} |")
    md += ["", "## Findings beyond the paper's claims", ""]
    for f in result.findings:
        md += [f"**{f.title}.** {f.measured}. {f.explanation}", ""]
    md += ["## Figures", ""]
    for fid, (stem, caption) in FIGURES.items():
        md += [f"### {caption}", "", f"![{caption}]({stem}.png)", "", f"Vector: [{stem}.svg]({stem}.svg)", ""]
    md += ["## The run", "", "| | |", "|---|---|"] + [f"| {k} | {v} |" for k, v in facts] + [""]
    md += ["Reproduce with `weaverbots reproduce --out DIR" + (" --quick" if quick else "")
           + f" --trials {trials}`; the results store in `DIR/store` makes a rerun instant.", ""]
    atomic_write_text(out / "report.md", "\n".join(md))

    e = html.escape
    rows = "".join(
        f"<tr class='{v.verdict.replace(' ', '-')}'><td>{i}</td><td>{e(v.figure)}</td><td>{e(v.statement)}</td>"
        f"<td>{e(v.measured)}</td><td><b>{e(v.verdict)}</b>: {e(v.explanation)}</td></tr>"
        for i, v in enumerate(result.verdicts, 1))
    figs = ""
    for fid, (stem, caption) in FIGURES.items():
        data = base64.b64encode((out / f"{stem}.png").read_bytes()).decode()
        figs += (f"<figure id='{fid}'><img alt='{e(caption)}' src='data:image/png;base64,{data}'>"
                 f"<figcaption>{e(caption)}</figcaption></figure>")
    finds = "".join(f"<p><b>{e(f.title)}.</b> {e(f.measured)}. {e(f.explanation)}</p>" for f in result.findings)
    facts_html = "".join(f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>" for k, v in facts)
    quick_html = "<p class='warn'>Quick plan: a smoke test, not findings.</p>" if quick else ""
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>weaverbots: reproduction report</title>
<style>
body{{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}}
table{{border-collapse:collapse;width:100%;margin:1em 0}}td,th{{border:1px solid #ccc;padding:.35em .5em;vertical-align:top;text-align:left;font-size:.92em}}
tr.holds td:last-child{{background:#e6f4e6}}tr.partly-holds td:last-child{{background:#fff4d6}}tr.does-not-hold td:last-child{{background:#fbe3e3}}
figure{{margin:1.5em 0}}img{{max-width:100%;border:1px solid #eee}}figcaption{{font-size:.9em;color:#555}}.warn{{background:#fff4d6;padding:.5em}}
</style></head><body>
<h1>weaverbots: reproduction of the paper's study</h1>
<p>{e(INTRO)}</p>{quick_html}
<p><b>Verdicts:</b> {e(_summary(result.verdicts))}.</p>
<h2>Claims</h2>
<table><tr><th>#</th><th>figure</th><th>the paper says</th><th>measured here</th><th>verdict</th></tr>{rows}</table>
<h2>Findings beyond the paper's claims</h2>{finds}
<h2>Figures</h2>{figs}
<h2>The run</h2><table>{facts_html}</table>
</body></html>
"""
    atomic_write_text(out / "report.html", page)
