"""Drawing figures into a folder: only what changed is drawn again, worker processes draw the same."""

from __future__ import annotations

import json
import os

import pytest

from weaverbots.plotting.drawing import INDEX, FigureDrawer, FigureJob

IDS, COLS = ["a", "b"], ["x", "y", "z"]
GRID = [["holds", "partly holds", "not tested"], ["does not hold", "holds", "holds"]]


def _job(stem: str, title: str) -> FigureJob:
    return FigureJob(stem, "fig_heatmap", (IDS, COLS, GRID, title))


def _draw(out, jobs, workers=1):
    with FigureDrawer(out, workers=workers) as drawer:
        drawer.submit(jobs)
        made = drawer.wait()
    return made, drawer


@pytest.mark.slow
def test_only_figures_whose_data_changed_are_drawn_again(tmp_path):
    made, first = _draw(tmp_path, [_job("one", "first"), _job("two", "second")])
    assert sorted(p.name for ps in made.values() for p in ps) == ["one.png", "one.svg", "two.png", "two.svg"]
    assert set(first.seconds) == {"one", "two"}
    stamp = {p: os.stat(p).st_mtime_ns for ps in made.values() for p in ps}
    index = json.loads((tmp_path / INDEX).read_text())
    again, second = _draw(tmp_path, [_job("one", "first"), _job("two", "second, changed")])
    assert set(second.seconds) == {"two"}  # the other's key is the one it was drawn from
    assert os.stat(tmp_path / "one.png").st_mtime_ns == stamp[tmp_path / "one.png"]
    assert json.loads((tmp_path / INDEX).read_text())["one"] == index["one"] != index["two"]
    (tmp_path / "one.svg").unlink()  # a file missing: drawn again, whatever the index says
    _, third = _draw(tmp_path, [_job("one", "first"), _job("two", "second, changed")])
    assert set(third.seconds) == {"one"} and (tmp_path / "one.svg").is_file()


@pytest.mark.slow
def test_lazy_arguments_are_computed_only_to_draw(tmp_path):
    calls = []

    def args():
        calls.append(1)
        return (IDS, COLS, GRID, "lazy")

    job = FigureJob("lazy", "fig_heatmap", args, data=("the rows it comes from",))
    _draw(tmp_path, [job])
    _draw(tmp_path, [job])
    assert calls == [1]
    with pytest.raises(TypeError, match="need the data"):
        FigureJob("bad", "fig_heatmap", args).key()


@pytest.mark.slow
def test_worker_processes_draw_the_same_figure_and_report_a_failure(tmp_path):
    (tmp_path / "here").mkdir()
    _draw(tmp_path / "here", [_job("one", "first")])
    jobs = [_job("one", "first"), _job("two", "second"), FigureJob("three", "no_such_figure")]
    (tmp_path / "there").mkdir()
    with FigureDrawer(tmp_path / "there", workers=2) as drawer:
        drawer.submit(jobs)
        with pytest.raises(AttributeError, match="no_such_figure"):
            drawer.wait()
    assert (tmp_path / "there" / "one.png").read_bytes() == (tmp_path / "here" / "one.png").read_bytes()
    # the figures drawn are in the index, the failed one is not: a rerun draws only it
    assert sorted(json.loads((tmp_path / "there" / INDEX).read_text())) == ["one", "two"]
