"""The reproduction's outputs: ``report.md``, a standalone ``report.html``,
``claims.json``, ``points.csv`` and the figures.

The report is built once as a list of blocks (headings, paragraphs, tables,
figures) and rendered to Markdown and HTML from the same blocks
(:mod:`.render`), so the two always say the same; :mod:`.figures` draws the
figures. Every sentence is computed from the verdicts and numbers.
"""

from __future__ import annotations

import json
import math
import platform
from datetime import datetime, timezone

from .. import __version__
from .._io import write_bytes, write_text
from .claims import CLAIMS
from .figures import FIGURES, extensions
from .grades import ENSEMBLE_HOLDS, ENSEMBLE_MOST, OUTCOMES, VERDICTS
from .readings import (absence_sentence, advantage_sentence, fractions_text, matrix_sentences, multiplicity,
                       multiplicity_sentence, rvb_advantage)
from .render import render_html, render_md
from .study import READINGS

OUTPUTS = ("report.md", "report.html", "claims.json", "points.csv", "figures.json")


def output_names(plan=None) -> list[str]:
    """Every file a run writes into its folder (checked before the run)."""
    exts = ("png", "svg") if plan is None else extensions(plan)
    return list(OUTPUTS) + [f"{stem}.{ext}" for stem, _ in FIGURES.values() for ext in exts]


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
        moved = {n: sum(any(k.split("=")[0] == n for k in a.changes()) for a in result.across) for n in dep}
        B.append(("p", "Verdicts move with: " + ", ".join(
            f"`{n}` ({k} claim{'' if k == 1 else 's'})" for n, k in moved.items()) + "."))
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


def claims_json(result, plan, *, trials, seed, quick) -> dict:
    """Every claim under every reading: grade, parts with their tests (p, Benjamini-Hochberg q,
    Monte Carlo error of a bootstrap), numbers with intervals, the test."""
    def vd(v):
        return {"verdict": v.verdict, "summary": v.summary, "parts": v.parts, "numbers": v.numbers,
                "tests": v.tests, "absence": v.absence}

    ctx = {c.key: c for c in result.contexts}
    contexts = {k: [{"claim": v.claim, **vd(v)} for v in vs] for k, vs in result.verdicts.items()}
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
            "contexts": contexts, "contexts_digest": contexts_digest(json.loads(_json(contexts)))}


def contexts_digest(contexts: dict) -> str:
    """A digest of ``claims.json``'s verdicts as they read back, so that a rerun knows a file edited since."""
    import hashlib

    text = json.dumps(contexts, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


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
