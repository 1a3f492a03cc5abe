"""The reproduction's outputs: ``report.md``, a standalone ``report.html``,
``claims.json``, ``points.csv`` and the figures.

The report is built once as a list of blocks (headings, paragraphs, tables,
figures) and rendered to Markdown and HTML from the same blocks, so the two
always say the same. Every sentence is computed from the verdicts and numbers.
"""

from __future__ import annotations

import base64
import html
import json
import math
import platform
from datetime import datetime, timezone
from pathlib import Path

from .. import __version__
from .._io import write_bytes, write_text
from ..scenarios import load_scenario
from .claims import CLAIMS, VERDICTS
from .readings import ENSEMBLE_MAJORITY, advantage_sentence, counted, matrix_sentences, rvb_advantage

#: Figure id -> (file stem, caption).
FIGURES = {
    "readings": ("claims_by_reading", "Every claim under leaf, shuffled and each fixed random order"),
    "orders": ("rvb_advantage_orders", "rvb's advantage under each fixed random order, leaf and shuffled"),
    "sensitivity": ("sensitivity", "Verdicts as each reconstructed parameter moves, and at other root seeds"),
    "fig4": ("fig04_leaf2", "Fig. 4: leaf2 (14 hard, 1 soft), random vs local vs exploring"),
    "fig10": ("fig10_s1", "Fig. 10: scenario 1, 3 levels, 8:1"),
    "fig11": ("fig11_s2", "Fig. 11: scenario 2, 4 levels, 8:1"),
    "fig12": ("fig12_s3", "Fig. 12: scenario 3, 7 levels, 18:1"),
    "fig13": ("fig13_s4", "Fig. 13: scenario 4, many best objects"),
    "fig14": ("fig14_alpha", "Fig. 14: rvb's advantage against alpha"),
    "fig15": ("fig15_ke_base", "Fig. 15: rvb's completion rate against KeBase"),
}
OUTPUTS = ("report.md", "report.html", "claims.json", "points.csv", "figures.json")


def _exts(plan) -> tuple[str, ...]:
    return ("png", "svg") if plan.vector else ("png",)


def output_names(plan=None) -> list[str]:
    """Every file a run writes into its folder (checked before the run)."""
    exts = ("png", "svg") if plan is None else _exts(plan)
    return list(OUTPUTS) + [f"{stem}.{ext}" for stem, _ in FIGURES.values() for ext in exts]


def _short(key: str) -> str:
    return key.removeprefix("set:")


#: Columns the figures drawn from the numbers read.
_FIG_COLS = ["part", "scenario", "rule", "robots", "alpha", "ke_base", "successes", "trials", "time_mean",
             "time_std", "time_limit", "params"]


def start_figures(out: Path, long, plan):
    """Start drawing the figures drawn from the numbers alone (Figs. 4, 10-15 and
    the orders) into ``out``, in worker processes beside the claims; returns the
    :class:`~weaverbots.plotting.drawing.FigureDrawer` for :func:`finish_figures`.

    A figure whose data and drawing code are those it was last drawn from
    (``figures.json`` keeps a key of each) and whose files are there is not
    drawn again: drawing is most of a rerun's time."""
    from ..plotting.drawing import FigureDrawer

    drawer = FigureDrawer(out, vector=plan.vector)
    try:
        drawer.submit(_number_figures(long, plan))
    except BaseException:
        drawer.close()
        raise
    return drawer


def finish_figures(drawer, result, plan) -> dict:
    """Add the claims' verdict grids, wait for every figure; figure id -> paths."""
    drawer.submit(_verdict_figures(result, plan))
    made = drawer.wait()
    return {fid: made[stem] for fid, (stem, _) in FIGURES.items()}


def _number_figures(long, plan) -> list:
    """The figures of :func:`start_figures`, each with only the rows it draws."""
    from ..plotting.drawing import FigureJob
    from .stats import diff_ci, rmst

    leaf = long[long.context == "leaf"]
    leaf = leaf.assign(rmst=rmst(leaf.successes, leaf.trials, leaf.time_mean, leaf.time_std, leaf.time_limit)[0])
    data = leaf[_FIG_COLS + ["rmst"]]
    jobs = [FigureJob(FIGURES["orders"][0], "fig_orders", (rvb_advantage(long, plan.coarse.robots),
                                                           plan.coarse.robots)),
            FigureJob(FIGURES["fig4"][0], "fig4", (data[data.scenario == "leaf2"],))]
    for fid, s in (("fig10", "s1"), ("fig11", "s2"), ("fig12", "s3"), ("fig13", "s4")):
        title = f"{FIGURES[fid][1].split(':')[0]}: {load_scenario(s).title} ({s})"
        jobs.append(FigureJob(FIGURES[fid][0], "fig_scenario", (data[data.scenario == s], s, title)))
    alpha = leaf[leaf.part == "alpha"]
    tail = f"{int(alpha.robots.iloc[0]) if len(alpha) else '?'} robots, KeBase=180 deg, layout leaf"
    # the intervals (statsmodels) are computed only when the figure is drawn
    jobs.append(FigureJob(FIGURES["fig14"][0], "fig14", lambda: (_alpha_advantage(alpha, diff_ci), tail),
                          data=(alpha[_FIG_COLS], tail)))
    jobs.append(FigureJob(FIGURES["fig15"][0], "fig15", (data[data.part == "ke"],)))
    return jobs


def _verdict_figures(result, plan) -> list:
    """The claims x readings and sensitivity grids (they need the verdicts)."""
    from ..plotting.drawing import FigureJob

    ids = [c.id for c in CLAIMS]
    cols = [k for k in result.verdicts if k in ("leaf", "shuffled") or k.startswith("fixed:")]
    grid = [[result.verdicts[k][i].verdict for k in cols] for i in range(len(ids))]
    scols = [k for k in result.verdicts if k == "leaf/coarse" or k.startswith(("set:", "seed:"))]
    sgrid = [[result.verdicts[k][i].verdict for k in scols] for i in range(len(ids))]
    labels = ["defaults" if k == "leaf/coarse" else _short(k) for k in scols]
    return [
        FigureJob(FIGURES["readings"][0], "fig_heatmap", (ids, cols, grid, "Claims x readings: leaf and shuffled "
                                                          "(full grid), each fixed random order (coarse grid)")),
        FigureJob(FIGURES["sensitivity"][0], "fig_heatmap", (ids, labels, sgrid, "Sensitivity (leaf, coarse grid): "
                                                             "each reconstructed parameter moved alone; other root "
                                                             "seeds"), {"highlight": 0}),
    ]


def _alpha_advantage(leaf, diff_ci):
    """Fig. 14's data: rvb's rate minus exploring's at each alpha, with 95% Newcomb intervals."""
    import pandas as pd

    rows = []
    for s in ("s1", "s2", "s3", "s4"):
        a = leaf[(leaf.part == "alpha") & (leaf.scenario == s)]
        rv, ex = a[a.rule == "rvb"].sort_values("alpha").drop_duplicates("alpha"), a[a.rule == "exploring"]
        if not len(rv) or not len(ex):
            continue
        e = ex.iloc[0]
        d, lo, hi = diff_ci(rv.successes, rv.trials, [e.successes] * len(rv), [e.trials] * len(rv))
        rows += [dict(scenario=s, alpha=x, diff=y, low=l, high=h) for x, y, l, h in zip(rv.alpha, d, lo, hi)]
    return pd.DataFrame(rows, columns=["scenario", "alpha", "diff", "low", "high"])


# -- blocks --------------------------------------------------------------------


def _fmt_frac(x) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.0%}"


def _ensemble_text(a) -> str:
    counts = ", ".join(counted(n, v) for v, n in a.ensemble.items())
    return f"**{a.ensemble_verdict}** ({_fmt_frac(a.fraction_holds)} hold; {counts})" if a.ensemble else "not run"


def _overrides_text(overrides: dict) -> str:
    if not overrides:
        return "none (the defaults of MODEL.md)"
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items())


def build_blocks(result, plan, *, trials, seed, quick) -> list[tuple]:
    acr = {a.claim: a for a in result.across}
    leaf = {v.claim: v for v in result.verdicts.get("leaf", [])}
    shuf = {v.claim: v for v in result.verdicts.get("shuffled", [])}
    B: list[tuple] = [("h1", "weaverbots: reproduction of the paper's study")]
    B.append(("p", "This report judges each claim of Phan & Russell's relative-value-based randomness paper "
                   "against this implementation of MODEL.md, with intervals and tests, under every reading of "
                   "the paper's layout, as each reconstructed parameter moves, and at several root seeds. The "
                   "paper's equations and figures were lost from its text, so the model is a reconstruction; "
                   "a claim that does not hold is reported as it came out."))
    varied = [n for n in result.overrides if n in ("alpha", "ke_base") or n in {p for p, _ in plan.perturbations}]
    B.append(("p", f"**What-if overrides applied to every point:** {_overrides_text(result.overrides)}. "
                   f"**Root seed:** {seed}. **Trials per point:** {trials}."
                   + (f" Where the study itself varies {', '.join(f'`{n}`' for n in varied)} (Fig. 14 sweeps "
                      "`alpha`, Fig. 15 `ke_base`, the sensitivity study moves each listed parameter), those "
                      "points take the study's value instead." if varied else "")))
    if quick:
        B.append(("p", "> Quick plan: few trials, robot counts and orders. A smoke test, not findings."))
    B.append(("h2", "Claims x readings"))
    B.append(("p", f"Each claim under `leaf` (the default layout), `shuffled` (a fresh order per trial) and an "
                   f"ensemble of {plan.orders} fixed random orders per scenario (`layout=fixed`, `layout_seed` "
                   f"0..{plan.orders - 1}; the paper's figures each came from one order). The ensemble's verdict "
                   f"is the one more than {ENSEMBLE_MAJORITY:.0%} of its orders give, else partly holds. "
                   "Sensitivity and seeds: leaf on the coarse grid."))
    rows = []
    for c in CLAIMS:
        a = acr[c.id]
        n_ch = len(a.changes())
        rows.append([c.id, c.figure, f"**{a.readings.get('leaf', 'not run')}**",
                     f"**{a.readings.get('shuffled', 'not run')}**", _ensemble_text(a),
                     f"{n_ch} of {len(a.sensitivity)}" if a.sensitivity else "not run",
                     ("stable" if a.stable else "**unstable**") + f" ({len(a.seeds)} seeds)"])
    B.append(("table", ["claim", "figure", "leaf", "shuffled", f"{plan.orders} fixed orders",
                        "perturbations that change it", "root seeds"], rows))
    for s in matrix_sentences(result.across, plan.orders):
        B.append(("p", s))
    adv = rvb_advantage(result.long, plan.coarse.robots)
    B.append(("p", advantage_sentence(adv) + f" (robot counts {', '.join(map(str, plan.coarse.robots))})."))
    B.append(("fig", "readings"))
    B.append(("fig", "orders"))

    B.append(("h2", "The claims, one by one"))
    for c in CLAIMS:
        a = acr[c.id]
        B.append(("h3", f"{c.id} ({c.figure})"))
        B.append(("p", f"> \"{c.words}\" (seed text, line {c.line})"))
        thr = "; ".join(f"`{k}` = {v[0]}: {v[1]}" for k, v in c.thresholds.items())
        B.append(("p", f"**Measured:** {c.quantity}. **Test:** {c.test}. **Thresholds:** {thr}."))
        for name, got in (("leaf", leaf), ("shuffled", shuf)):
            if c.id in got:
                v = got[c.id]
                B.append(("p", f"**{name}: {v.verdict}.** {v.summary}." + (f" Parts: {v.parts_text()}." if v.parts
                                                                          else "")))
        B.append(("p", f"**{plan.orders} fixed orders:** {_ensemble_text(a)}. **Sensitivity:** "
                       f"{a.sensitivity_sentence()} **Seeds:** {a.stability_sentence()}"))

    B.append(("h2", "Provenance: what the paper states and what is reconstructed"))
    from .provenance import sources

    rows = [[s.name, s.value, "stated" if s.stated else "reconstructed",
             (f"\"{s.quote}\"" + (f" (line {s.line})" if s.line else "")) if s.quote else "",
             f"MODEL.md section {s.model}" if s.model else ""]
            for s in sources(result.overrides, plan.full.sensitivity_robots)]
    B.append(("table", ["setting", "value used", "source", "the paper", "reconstruction"], rows))

    B.append(("h2", "Sensitivity to the reconstruction"))
    B.append(("p", "Each reconstructed parameter moved alone to a plausible value around its default, all else "
                   "at the defaults (leaf, coarse grid); `alpha` and `ke_base` are those of Figs. 10-13's curves."))
    B.append(("fig", "sensitivity"))
    rows = [[c.id, acr[c.id].sensitivity_sentence()] for c in CLAIMS]
    B.append(("table", ["claim", "depends on"], rows))
    dep = sorted({k.split("=")[0] for a in result.across for k in a.changes()})
    if dep:
        B.append(("p", "Verdicts move with: " + ", ".join(
            f"`{n}` ({sum(any(k.split('=')[0] == n for k in a.changes()) for a in result.across)} claims)"
            for n in dep) + "."))

    B.append(("h2", "Stability across root seeds"))
    seeds = sorted({s for a in result.across for s in a.seeds})
    rows = [[c.id] + [acr[c.id].seeds.get(s, "") for s in seeds] + ["stable" if acr[c.id].stable else "**unstable**"]
            for c in CLAIMS]
    B.append(("table", ["claim"] + [f"seed {s}" for s in seeds] + [""], rows))
    unstable = [a.claim for a in result.across if not a.stable]
    B.append(("p", f"{len(unstable)} of {len(CLAIMS)} verdicts change with the root seed"
                   + (": " + ", ".join(unstable) + "." if unstable else ".")))

    alt = [k for k in result.verdicts if k.startswith("leaf@")]
    if alt:
        k = alt[0]
        ids = [c.id for c in CLAIMS if c.figure in ("Fig. 14", "Fig. 15")]
        alt_v = {v.claim: v for v in result.verdicts[k]}
        diff = [i for i in ids if alt_v[i].verdict != leaf[i].verdict]
        at, base = k.split("@")[1], plan.full.sensitivity_robots
        B.append(("h2", f"Figs. 14-15 at {at} robots"))
        B.append(("p", f"The paper does not say at how many robots it measured Figs. 14-15. At {at} robots "
                       f"instead of {base}, {len(diff)} of their {len(ids)} verdicts "
                       + ("changes" if len(diff) == 1 else "change")
                       + (": " + ", ".join(f"{i} ({leaf[i].verdict} at {base}, {alt_v[i].verdict} at {at})"
                                           for i in diff) if diff else "") + "."))

    B.append(("h2", "The paper's figures (leaf)"))
    for fid in ("fig4", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15"):
        B.append(("fig", fid))
    return B


def _facts(result, plan, trials, seed, quick) -> list[tuple[str, str]]:
    pts = result.points
    t = result.timings
    return [
        ("weaverbots version", __version__),
        ("engine", ", ".join(sorted(set(pts.engine)))),
        ("trials per point", str(trials)),
        ("points", f"{len(pts)} ({result.computed} computed now, {result.reused} reused from the stores)"),
        ("trials in all", f"{int(pts.trials.sum()):,}"),
        ("root seeds", ", ".join(str(seed + k) for k in range(plan.seeds))),
        ("plan", "quick (a smoke test, not a result)" if quick else "full"),
        ("full grid (leaf, shuffled)", f"robots {plan.full.robots[0]}..{plan.full.robots[-1]}; alphas "
         f"{', '.join(f'{a:g}' for a in plan.full.alphas)}; KeBase {', '.join(f'{k:g}' for k in plan.full.ke_bases)}"),
        ("coarse grid (orders, sensitivity, seeds)", f"robots {', '.join(map(str, plan.coarse.robots))}; alphas "
         f"{', '.join(f'{a:g}' for a in plan.coarse.alphas)}; KeBase {', '.join(f'{k:g}' for k in plan.coarse.ke_bases)}"),
        ("Figs. 14-15 at", f"{plan.full.sensitivity_robots} robots"),
        ("what-if overrides", _overrides_text(result.overrides)),
        ("wall time", f"{result.wall_time:.1f} s: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items())),
        ("machine", f"{platform.machine()}, Python {platform.python_version()}"),
        ("written", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")),
    ]


def _command(result, trials, seed, quick) -> str:
    sets = "".join(f" --set {k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in result.overrides.items())
    return f"weaverbots reproduce --out DIR --trials {trials} --seed {seed}" + (" --quick" if quick else "") + sets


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


def claims_json(result, plan, *, trials, seed, quick) -> dict:
    """Every claim under every reading: verdict, numbers with intervals, the test."""
    def vd(v):
        return {"verdict": v.verdict, "summary": v.summary, "parts": v.parts, "numbers": v.numbers}

    ctx = {c.key: c for c in result.contexts}
    claims = []
    for i, c in enumerate(CLAIMS):
        a = result.across[i]
        claims.append({
            "id": c.id, "figure": c.figure, "words": c.words, "seed_line": c.line, "quantity": c.quantity,
            "test": c.test, "thresholds": {k: {"value": v[0], "reason": v[1]} for k, v in c.thresholds.items()},
            "readings": {k: vd(result.verdicts[k][i]) for k in result.verdicts if ctx[k].kind == "reading"},
            "fixed_orders": {
                "verdict": a.ensemble_verdict, "fraction_holds": None if math.isnan(a.fraction_holds) else a.fraction_holds,
                "counts": a.ensemble,
                "orders": [{"layout_seed": ctx[k].layout_seed, **vd(result.verdicts[k][i])}
                           for k in result.verdicts if ctx[k].kind == "ensemble"]},
            "sensitivity": {"defaults": a.baseline, **a.sensitivity},
            "sensitivity_summary": a.sensitivity_sentence(),
            "seeds": {str(s): v for s, v in a.seeds.items()}, "stable": a.stable,
            "other": {k: vd(result.verdicts[k][i]) for k in result.verdicts if ctx[k].kind == "alt"},
        })
    return {"weaverbots": __version__, "trials": trials, "seed": seed, "quick": quick,
            "overrides": result.overrides, "orders": plan.orders, "points": len(result.points),
            "computed": result.computed, "reused": result.reused, "trials_in_all": int(result.points.trials.sum()),
            "timings": result.timings, "verdicts": list(VERDICTS), "claims": claims,
            # every context's verdicts, and the digest of what they were judged on
            "digest": result.digest,
            "contexts": {k: [{"claim": v.claim, **vd(v)} for v in vs] for k, vs in result.verdicts.items()}}


def points_csv(points) -> str:
    df = points.drop(columns=[c for c in ("params",) if c in points])
    for col in df.columns:
        if df[col].dtype == object:
            df[col] = [json.dumps(x) if isinstance(x, (list, dict, tuple)) else x for x in df[col]]
    return df.to_csv(index=False)


def _json(obj) -> str:
    """JSON with NaN and infinities as null (JSON has neither).

    The C encoder (no indent) writes them as bare ``NaN``/``Infinity`` tokens,
    which are then replaced: ten times faster than cleaning the tree in Python
    first, which matters for the thousands of numbers of the ensemble."""
    import re

    text = json.dumps(obj, separators=(",", ":"))
    return re.sub(r"(?<=[\[,:])(?:NaN|-?Infinity)(?=[,\]}])", "null", text) + "\n"


def write_outputs(result, plan, *, trials, seed, quick) -> None:
    """Write ``claims.json``, ``points.csv``, ``report.md`` and ``report.html``."""
    out = result.out
    write_text(out / "claims.json", _json(claims_json(result, plan, trials=trials, seed=seed, quick=quick)), "out")
    write_text(out / "points.csv", points_csv(result.points), "out")
    blocks = build_blocks(result, plan, trials=trials, seed=seed, quick=quick)
    blocks.append(("h2", "The run"))
    blocks.append(("table", ["", ""], [[k, v] for k, v in _facts(result, plan, trials, seed, quick)]))
    blocks.append(("p", f"Reproduce with `{_command(result, trials, seed, quick)}`; the results stores in `DIR` "
                        "make a rerun fast."))
    write_text(out / "report.md", render_md(blocks, plan.vector), "out")
    if result.figures:
        write_bytes(out / "report.html", render_html(blocks, out).encode("utf-8"), "out")
