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
from .claims import CLAIMS
from .grades import ENSEMBLE_HOLDS, ENSEMBLE_MOST, OUTCOMES, VERDICTS
from .readings import (absence_sentence, advantage_sentence, fractions_text, matrix_sentences, multiplicity,
                       multiplicity_sentence, rvb_advantage)
from .study import READINGS

#: Figure id -> (file stem, caption).
FIGURES = {
    "readings": ("claims_by_reading", "Every claim under leaf and shuffled at each root seed, and under each fixed "
                 "random order"),
    "orders": ("rvb_advantage_orders", "rvb's advantage under each fixed random order, leaf and shuffled"),
    "sensitivity": ("sensitivity", "Verdicts as each reconstructed parameter moves"),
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


def _key(*parts) -> str:
    """A digest of a figure's inputs: the same inputs draw the same figure."""
    import hashlib

    h = hashlib.sha256(__version__.encode())
    for p in parts:
        h.update(b"\x00")
        h.update(p.to_csv(index=False).encode() if hasattr(p, "to_csv") else repr(p).encode())
    return h.hexdigest()


_FIG_COLS = ["part", "scenario", "rule", "robots", "alpha", "ke_base", "successes", "trials", "time_mean",
             "time_std", "time_limit"]


def draw_figures(result, plan) -> dict:
    """Draw every figure into ``result.out``; returns figure id -> paths.

    A figure whose inputs are those it was last drawn from (``figures.json``
    keeps a digest of each) and whose files are there is not drawn again:
    drawing is most of a rerun's time."""
    from ..plotting import figures as F

    out, long = result.out, result.long
    index_path = out / "figures.json"
    try:
        done = json.loads(index_path.read_text()) if index_path.is_file() else {}
    except (OSError, ValueError):
        done = {}
    made, keys = {}, {}

    def draw(fid, key, build):
        stem = FIGURES[fid][0]
        paths = [out / f"{stem}.{ext}" for ext in _exts(plan)]
        keys[stem] = key
        if done.get(stem) == key and all(p.is_file() for p in paths):
            made[fid] = paths
        else:
            fig = build()
            made[fid] = F.save(fig, out, stem, vector=plan.vector)

    from .stats import diff_ci, rmst

    leaf = long[long.context == "leaf"]
    leaf = leaf.assign(rmst=rmst(leaf.successes, leaf.trials, leaf.time_mean, leaf.time_std, leaf.time_limit)[0])
    ids = [c.id for c in CLAIMS]
    kinds = {c.key: c.kind for c in result.contexts}
    cols = [k for r in READINGS for k in result.verdicts if k == r or (kinds[k] == "seed" and k.startswith(r + "/"))]
    cols += [k for k in result.verdicts if kinds[k] == "ensemble"]
    grid = [[result.verdicts[k][i].verdict for k in cols] for i in range(len(ids))]
    draw("readings", _key("readings", ids, cols, grid), lambda: F.fig_heatmap(
        ids, cols, grid, "Claims x readings: leaf and shuffled at each root seed (full grid), each fixed random "
        "order (coarse grid)"))
    adv = rvb_advantage(long, plan.coarse.robots)
    draw("orders", _key("orders", adv, plan.coarse.robots), lambda: F.fig_orders(adv, plan.coarse.robots))
    scols = [k for k in result.verdicts if kinds[k] in ("baseline", "sensitivity")]
    sgrid = [[result.verdicts[k][i].verdict for k in scols] for i in range(len(ids))]
    labels = ["defaults" if k == "leaf/coarse" else _short(k) for k in scols]
    draw("sensitivity", _key("sensitivity", ids, labels, sgrid), lambda: F.fig_heatmap(
        ids, labels, sgrid, "Sensitivity (leaf, coarse grid): each reconstructed parameter moved alone",
        highlight=0))
    data = leaf[_FIG_COLS]
    params = json.dumps(leaf.params.iloc[0], sort_keys=True) if len(leaf) else ""
    draw("fig4", _key("fig4", data[data.scenario == "leaf2"], params), lambda: F.fig4(leaf))
    for fid, s in (("fig10", "s1"), ("fig11", "s2"), ("fig12", "s3"), ("fig13", "s4")):
        title = f"{FIGURES[fid][1].split(':')[0]}: {load_scenario(s).title} ({s})"
        draw(fid, _key(fid, data[data.scenario == s], params, title),
             lambda s=s, title=title: F.fig_scenario(leaf, s, title))
    alpha_rows = leaf[leaf.part == "alpha"]
    tail = f"{int(alpha_rows.robots.iloc[0]) if len(alpha_rows) else '?'} robots, KeBase=180 deg, layout leaf"
    # the intervals (statsmodels) are computed only when the figure is drawn
    draw("fig14", _key("fig14", data[data.part == "alpha"], tail),
         lambda: F.fig14(_alpha_advantage(leaf, diff_ci), tail))
    draw("fig15", _key("fig15", data[data.part == "ke"], params), lambda: F.fig15(leaf))
    write_text(index_path, json.dumps(keys, indent=1), "out")
    return made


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


def _ensemble_text(a) -> str:
    return f"**{a.ensemble_verdict}** ({fractions_text(a)} of the orders)" if a.ensemble else "not run"


def _overrides_text(overrides: dict) -> str:
    if not overrides:
        return "none (the defaults of MODEL.md)"
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items())


def _verdicts_of(result, key) -> dict:
    return {v.claim: v for v in result.verdicts.get(key, [])}


def _header_blocks(result, plan, trials, seed, quick) -> list[tuple]:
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
    return B


def _grades_text() -> str:
    return ("A claim's parts each come out supported, contradicted, inconclusive or not testable; the claim "
            "**holds** when every part is supported, **partly holds** when some are, **does not hold** when none "
            "is and at least one is contradicted, is **inconclusive** when none is supported and none "
            "contradicted, and is **not tested** when no part could be. The ensemble of fixed orders, from the "
            f"fractions of its orders: holds where the claim holds under at least {ENSEMBLE_HOLDS:.0%} of them; "
            f"else does not hold where it does not hold under more than {ENSEMBLE_MOST:.0%}; else partly holds "
            "where it holds under some or partly holds under most; else does not hold where most contradict a "
            "part; else inconclusive. The fraction of orders under each grade is shown beside it.")


def _matrix_blocks(result, plan) -> list[tuple]:
    acr = {a.claim: a for a in result.across}
    B: list[tuple] = [("h2", "Claims x readings")]
    B.append(("p", f"Each claim under `leaf` (the default layout), `shuffled` (a fresh order per trial) and an "
                   f"ensemble of {plan.orders} fixed random orders per scenario (`layout=fixed`, `layout_seed` "
                   f"0..{plan.orders - 1}; the paper's figures each came from one order). " + _grades_text()
                   + f" Root seeds: leaf and shuffled on their full grid at {plan.seeds} seeds; sensitivity: "
                   "leaf on the coarse grid."))
    rows = []
    for c in CLAIMS:
        a = acr[c.id]
        rows.append([c.id, c.figure, f"**{a.readings.get('leaf', 'not run')}**",
                     f"**{a.readings.get('shuffled', 'not run')}**", _ensemble_text(a),
                     f"{len(a.changes())} of {len(a.sensitivity)}" if a.sensitivity else "not run",
                     ("stable" if a.stable else "**unstable**") + f" ({max(map(len, a.seeds.values()), default=0)} seeds)"])
    B.append(("table", ["claim", "figure", "leaf", "shuffled", f"{plan.orders} fixed orders",
                        "perturbations that change it", "root seeds"], rows))
    B += [("p", s) for s in matrix_sentences(result.across, plan.orders)]
    adv = rvb_advantage(result.long, plan.coarse.robots)
    B.append(("p", advantage_sentence(adv) + f" (robot counts {', '.join(map(str, plan.coarse.robots))})."))
    B += [("fig", "readings"), ("fig", "orders")]
    return B


def _evidence_blocks(result) -> list[tuple]:
    """Multiplicity across claims, and the grades decided by absence of evidence."""
    B: list[tuple] = [("h2", "Multiplicity and absence of evidence")]
    B.append(("p", "Holm's correction holds each claim's own tests together. Across claims, every part's test "
                   "(the one-sided p-value of its claimed direction) gets a Benjamini-Hochberg q over all the "
                   "parts of a reading (in `claims.json`, with each part)."))
    for reading in READINGS:
        if reading in result.verdicts:
            B.append(("p", multiplicity_sentence(reading, multiplicity(result.verdicts[reading]))))
    B.append(("p", "A part can be supported without a significant test in its favour: a best rate whose interval "
                   "reaches 95%, an alpha not significantly worse than the best. Such a part rests on absence of "
                   "evidence, and so does a part inconclusive where a parameter's range ends (KeBase 180)."))
    for reading in READINGS:
        if reading in result.verdicts:
            B.append(("p", absence_sentence(reading, result.verdicts[reading])))
    return B


def _tests_text(v) -> str:
    return "; ".join(f"{k} p = {t['p']:.2g}, q = {t['q']:.2g}" for k, t in v.tests.items()
                     if t.get("p") is not None and t.get("q") is not None)


def _claim_blocks(result, plan) -> list[tuple]:
    acr = {a.claim: a for a in result.across}
    got = {r: _verdicts_of(result, r) for r in READINGS}
    B: list[tuple] = [("h2", "The claims, one by one")]
    for c in CLAIMS:
        a = acr[c.id]
        B.append(("h3", f"{c.id} ({c.figure})"))
        B.append(("p", f"> \"{c.words}\" (seed text, line {c.line})"))
        thr = "; ".join(f"`{k}` = {v[0]}: {v[1]}" for k, v in c.thresholds.items())
        B.append(("p", f"**Measured:** {c.quantity}. **Test:** {c.test}. **Thresholds:** {thr}."))
        for name, vs in got.items():
            if c.id in vs:
                v = vs[c.id]
                B.append(("p", f"**{name}: {v.verdict}.** {v.summary}."
                               + (f" Parts: {v.parts_text()}." if v.parts else "")
                               + (f" Tests: {_tests_text(v)}." if _tests_text(v) else "")))
        B.append(("p", f"**{plan.orders} fixed orders:** {_ensemble_text(a)}. **Sensitivity:** "
                       f"{a.sensitivity_sentence()} **Seeds:** {a.stability_sentence()}"))
    return B


def _provenance_blocks(result, plan) -> list[tuple]:
    from .provenance import sources

    rows = [[s.name, s.value, "stated" if s.stated else "reconstructed",
             (f"\"{s.quote}\"" + (f" (line {s.line})" if s.line else "")) if s.quote else "",
             f"MODEL.md section {s.model}" if s.model else ""]
            for s in sources(result.overrides, plan.full.sensitivity_robots)]
    return [("h2", "Provenance: what the paper states and what is reconstructed"),
            ("table", ["setting", "value used", "source", "the paper", "reconstruction"], rows)]


def _sensitivity_blocks(result) -> list[tuple]:
    B: list[tuple] = [("h2", "Sensitivity to the reconstruction")]
    B.append(("p", "Each reconstructed parameter moved alone to a plausible value around its default, all else "
                   "at the defaults (leaf, coarse grid); `alpha` and `ke_base` are those of Figs. 10-13's curves."))
    B.append(("fig", "sensitivity"))
    acr = {a.claim: a for a in result.across}
    B.append(("table", ["claim", "depends on"], [[c.id, acr[c.id].sensitivity_sentence()] for c in CLAIMS]))
    dep = sorted({k.split("=")[0] for a in result.across for k in a.changes()})
    if dep:
        B.append(("p", "Verdicts move with: " + ", ".join(
            f"`{n}` ({sum(any(k.split('=')[0] == n for k in a.changes()) for a in result.across)} claims)"
            for n in dep) + "."))
    return B


def _stability_blocks(result) -> list[tuple]:
    B: list[tuple] = [("h2", "Stability across root seeds")]
    B.append(("p", "The headline readings, leaf and shuffled on their full grid, at each root seed. A claim is "
                   "unstable when its grade or any of its parts changes with the seed."))
    cols = [(r, s) for r in READINGS for s in sorted({s for a in result.across for s in a.seeds.get(r, {})})]
    rows = [[a.claim] + [a.seeds.get(r, {}).get(s, "") for r, s in cols] + ["stable" if a.stable else "**unstable**"]
            for a in result.across]
    B.append(("table", ["claim"] + [f"{r}, seed {s}" for r, s in cols] + [""], rows))
    unstable = [a for a in result.across if not a.stable]
    B.append(("p", f"{len(unstable)} of {len(CLAIMS)} claims change with the root seed"
                   + (": " + " ".join(f"{a.claim}: {a.stability_sentence()}" for a in unstable) if unstable
                      else ", in grade or in any part.")))
    return B


def _alt_blocks(result, plan) -> list[tuple]:
    alt = [k for k in result.verdicts if k.startswith("leaf@")]
    if not alt:
        return []
    k, leaf = alt[0], _verdicts_of(result, "leaf")
    ids = [c.id for c in CLAIMS if c.figure in ("Fig. 14", "Fig. 15")]
    alt_v = _verdicts_of(result, k)
    diff = [i for i in ids if alt_v[i].verdict != leaf[i].verdict]
    at, base = k.split("@")[1], plan.full.sensitivity_robots
    return [("h2", f"Figs. 14-15 at {at} robots"),
            ("p", f"The paper does not say at how many robots it measured Figs. 14-15. At {at} robots "
                  f"instead of {base}, {len(diff)} of their {len(ids)} verdicts "
                  + ("changes" if len(diff) == 1 else "change")
                  + (": " + ", ".join(f"{i} ({leaf[i].verdict} at {base}, {alt_v[i].verdict} at {at})"
                                      for i in diff) if diff else "") + ".")]


def build_blocks(result, plan, *, trials, seed, quick) -> list[tuple]:
    """The report, section by section, as blocks (rendered by :func:`render_md` and :func:`render_html`)."""
    return (_header_blocks(result, plan, trials, seed, quick) + _matrix_blocks(result, plan)
            + _evidence_blocks(result) + _claim_blocks(result, plan) + _provenance_blocks(result, plan)
            + _sensitivity_blocks(result) + _stability_blocks(result) + _alt_blocks(result, plan)
            + [("h2", "The paper's figures (leaf)")]
            + [("fig", fid) for fid in ("fig4", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15")])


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
    """Every claim under every reading: grade, parts with their tests (p, Benjamini-Hochberg q,
    Monte Carlo error of a bootstrap), numbers with intervals, the test."""
    def vd(v):
        return {"verdict": v.verdict, "summary": v.summary, "parts": v.parts, "numbers": v.numbers,
                "tests": v.tests, "absence": v.absence}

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
                "fractions": a.fractions(), "counts": a.ensemble,
                "orders": [{"layout_seed": ctx[k].layout_seed, **vd(result.verdicts[k][i])}
                           for k in result.verdicts if ctx[k].kind == "ensemble"]},
            "sensitivity": {"defaults": a.baseline, **a.sensitivity},
            "sensitivity_summary": a.sensitivity_sentence(),
            "seeds": {r: {str(s): v for s, v in by.items()} for r, by in a.seeds.items()}, "stable": a.stable,
            "parts_that_move": {r: {k: {str(s): o for s, o in v.items()} for k, v in m.items()}
                                for r, m in a.moved().items()},
            "stability_summary": a.stability_sentence(),
            "other": {k: vd(result.verdicts[k][i]) for k in result.verdicts if ctx[k].kind == "alt"},
        })
    return {"weaverbots": __version__, "trials": trials, "seed": seed, "quick": quick,
            "overrides": result.overrides, "orders": plan.orders, "points": len(result.points),
            "computed": result.computed, "reused": result.reused, "trials_in_all": int(result.points.trials.sum()),
            "timings": result.timings, "verdicts": list(VERDICTS), "outcomes": list(OUTCOMES),
            "ensemble_rule": {"holds_at_least": ENSEMBLE_HOLDS, "most": ENSEMBLE_MOST,
                              "rule": _grades_text().split("The ensemble of fixed orders, ")[1]},
            "multiplicity": {r: {**multiplicity(result.verdicts[r]),
                                 "sentence": multiplicity_sentence(r, multiplicity(result.verdicts[r]))}
                             for r in READINGS if r in result.verdicts},
            "absence": {r: absence_sentence(r, result.verdicts[r]) for r in READINGS if r in result.verdicts},
            "claims": claims,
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
