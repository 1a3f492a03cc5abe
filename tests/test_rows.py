"""Result rows (weaverbots.results): one row whether a point was computed or read from a store."""

from __future__ import annotations

import json
import math

import weaverbots as wb
from weaverbots.engines import run_point
from weaverbots.experiments import run_sweep
from weaverbots.experiments.grid import identity
from weaverbots.params import ADDED, defaults, names
from weaverbots.results import (MEASURES, columns, params_dict, result_row, row_from_stored, rows_to_dataframe,
                                store_record)
from weaverbots.storage import open_store


def _point():
    return wb.load_scenario("s2").params(rule="rvb", robots=7)


def test_the_measures_are_the_ones_a_point_is_summarised_into():
    m = run_point(_point(), 20, 1, engine="reference").to_dict()
    assert set(MEASURES) == set(m) - {"trials"}
    cols = columns()
    assert cols[:3] == ["scenario", "rule", "robots"]
    assert [c for c in cols if c in MEASURES] == list(MEASURES)
    assert set(names()) <= set(cols) and "dynamics" in cols


def test_a_parameter_missing_from_a_stored_text_takes_its_default():
    p = _point()
    d = json.loads(p.canonical_json())
    assert [n for n in ADDED if n not in d] == list(ADDED)  # at their default: left out of the identity
    del d["rvb_on_equal"]  # as if rvb_on_equal had been added after this row was stored
    got = params_dict(json.dumps(d))
    assert list(got) == list(names())
    assert got == {**p.to_dict(), "rvb_on_equal": defaults()["rvb_on_equal"]}


def test_a_computed_row_and_its_stored_copy_are_the_same_row(tmp_path):
    p = _point()
    df = run_sweep([("mine", p)], 20, 3, engine="reference", workers=1, store=tmp_path / "s")
    computed = df.iloc[0].to_dict()
    with open_store(tmp_path / "s") as st:
        (stored,) = st.lookup(st.keys())[0].values()
    back = row_from_stored(stored, reused=False)
    assert set(back) == set(computed)
    for k, v in back.items():
        assert v == computed[k] or (isinstance(v, float) and math.isnan(v) and math.isnan(computed[k])), k
    record = store_record(back, stored["params_json"], stored["computed_at"])
    assert {k: record[k] for k in record} == {k: stored[k] for k in record}


def test_a_row_carries_the_one_point_seed(tmp_path):
    """The row's ``point_seed`` is the frozen seed of the point, as 16 hex digits.

    The expected values are written out, not recomputed: a point's seed is
    part of its outcomes (MODEL.md section 10; ``check_outcomes.py`` holds the
    same). Mutations tried: the hash's personalisation changed, the runner
    handing the rows another root seed's point seed, ``{pseed:x}`` without
    the zero padding: each fails here.
    """
    p = _point()
    for seed, expected in ((0, "f3b37b083e30416c"), (3, "a2b339d6af0a61da")):
        df = run_sweep([("s2", p)], 5, seed, engine="reference", workers=1, store=tmp_path / f"s{seed}")
        assert df["point_seed"].tolist() == [expected]
        with open_store(tmp_path / f"s{seed}") as st:
            assert st.to_dataframe()["point_seed"].tolist() == [expected]
    m = run_point(p, 5, 0, engine="reference")
    row = result_row("s2", identity(p), m, trials=5, seed=0, pseed=0xAB, engine="reference", version="x")
    assert row["point_seed"] == "00000000000000ab" and row["dynamics"] == 1
    frame = rows_to_dataframe([row])
    assert list(frame.columns) == columns() and list(frame["state_units"][0]) == list(p.state_units)


def test_minus_zero_is_one_point():
    """Params(alpha=-0.0) == Params(alpha=0.0): one canonical text, one seed, one
    store key, whichever the identity cache saw first."""
    minus = _point().replace(alpha=-0.0)
    plus = _point().replace(alpha=0.0)
    assert minus == plus and hash(minus) == hash(plus)
    assert identity(minus) == identity(plus) == minus.canonical_json() == plus.canonical_json()
    assert '"alpha":0.0' in minus.canonical_json()
    assert math.copysign(1.0, minus.alpha) == 1.0
