"""Views of one trial: the behaviour chart's segments, the files each format writes,
and one clear error line (and nothing half-written) for bad output paths."""

from __future__ import annotations

import base64
import json
import math
import os
import re
import stat
import subprocess
import sys

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.cli import main
from weaverbots.plotting import render_view
from weaverbots.plotting.trace_view import (SCAN_RADIUS, WAIT_RADIUS, Completion, Segment, behaviour_segments,
                                            best_objects, completion, frame_steps, outcome_text, robot_positions,
                                            wait_slots)

# s1, rvb, 8 robots, seed 2: a success at time 211 (checked below), short enough to render fast.
VIEW = ["view", "--scenario", "s1", "--rule", "rvb", "--robots", "8", "--seed", "2"]


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def trace():
    return wb.trace_trial(wb.load_scenario("s1").params(rule="rvb", robots=8), seed=2)


def _always0(**changes):
    """Every robot goes to object 0, the only best one: a timeline checkable by hand."""
    values = dict(state_units=[2, 1], layout="given", rule="test-always0", robots=3)
    values.update(changes)
    return wb.trace_trial(wb.Params.from_mapping(values), seed=0)


# --- what the chart draws -------------------------------------------------------------


def test_segments_of_a_hand_checked_success():
    # Robot r is released at 10 r, scans in that step, decides in the next
    # (row t+1 is F), travels 3 steps and waits from row t+4. Robot 2 arrives in
    # step 24: three at object 0, time consumption 25.
    tr = _always0()
    segs = behaviour_segments(tr)
    assert segs == [
        Segment(0, "S", -1, 0, 1), Segment(0, "F", 0, 1, 4), Segment(0, "W", 0, 4, 25, slot=0),
        Segment(1, "S", -1, 10, 11), Segment(1, "F", 0, 11, 14), Segment(1, "W", 0, 14, 25, slot=1),
        Segment(2, "S", -1, 20, 21), Segment(2, "F", 0, 21, 24), Segment(2, "W", 0, 24, 25, slot=2),
    ]
    assert completion(tr) == Completion(step=24, time=25, target=0, robots=(0, 1, 2))
    assert tr.result.time == 25 and tr.steps == 25  # the chart ends at the completion line
    assert best_objects(tr) == [0]
    assert outcome_text(tr) == "success: time 25 (step 24), object 0 (U=2), robots 0, 1, 2"


def test_segments_with_giving_up_and_lanes_reused():
    # w_time=5: robot 0 waits rows 4..8, gives up in step 9 (B rows 9..11), is
    # back in S at step 12 (S rows 12..13), decides in step 13, waits again from
    # row 17. Robot 1 is already waiting there (rows 14..18, lane 0), so robot 0
    # takes lane 1 this time. Never three at once: the trial fails at 30 steps.
    tr = _always0(w_time=5, time_limit=30)
    r0 = [s for s in behaviour_segments(tr) if s.robot == 0]
    assert r0 == [
        Segment(0, "S", -1, 0, 1), Segment(0, "F", 0, 1, 4), Segment(0, "W", 0, 4, 9, slot=0),
        Segment(0, "B", 0, 9, 12), Segment(0, "S", -1, 12, 14), Segment(0, "F", 0, 14, 17),
        Segment(0, "W", 0, 17, 22, slot=1), Segment(0, "B", 0, 22, 25), Segment(0, "S", -1, 25, 27),
        Segment(0, "F", 0, 27, 30),
    ]
    r1_waits = [s for s in behaviour_segments(tr) if s.robot == 1 and s.state == "W"]
    assert r1_waits[0] == Segment(1, "W", 0, 14, 19, slot=0)
    assert completion(tr) is None
    assert outcome_text(tr) == "not finished within time_limit=30 steps"


def test_segments_cover_every_active_row(trace):
    # Segments tile each robot's active rows exactly once, with its state and target.
    segs = behaviour_segments(trace)
    letters = "-SFWB"
    for r in range(trace.state.shape[1]):
        covered = np.zeros(trace.steps, dtype=int)
        for s in (s for s in segs if s.robot == r):
            covered[s.start:s.stop] += 1
            assert {letters[c] for c in trace.state[s.start:s.stop, r]} == {s.state}
            if s.state != "S":
                assert set(trace.target[s.start:s.stop, r].tolist()) == {s.target}
        assert np.array_equal(covered, (trace.state[:, r] != 0).astype(int))
    # stacked lanes: the robots waiting at an object at once have distinct lanes,
    # so the stack's height is N_i
    slots = wait_slots(trace, segs)
    for t in range(trace.steps):
        for k in range(len(trace.state_units)):
            here = slots[t][(trace.state[t] == 3) & (trace.target[t] == k)]
            assert len(set(here.tolist())) == len(here) == trace.occupancy[t, k]


def test_robot_positions_follow_the_states():
    tr = _always0()
    x, y = robot_positions(tr)
    # object 0 is drawn at the bottom of the circle
    assert (x[24, 0], y[24, 0]) == pytest.approx((0.0, -WAIT_RADIUS))
    assert math.hypot(x[24, 1], y[24, 1]) < WAIT_RADIUS  # second lane, further in
    assert math.hypot(x[0, 0], y[0, 0]) == pytest.approx(SCAN_RADIUS)  # scanning at the centre
    r_f = [math.hypot(x[t, 0], y[t, 0]) for t in (1, 2, 3)]  # moving out, step by step
    assert r_f == pytest.approx([WAIT_RADIUS * k / 4 for k in (1, 2, 3)])
    assert np.isnan(x[5, 1]) and np.isnan(y[5, 1])  # robot 1 not yet released


def test_frame_steps_subsample_long_trials_and_keep_the_end():
    assert frame_steps(100, 240).tolist() == list(range(100))
    rows = frame_steps(1000, 240)
    assert len(rows) <= 240 and rows[0] == 0 and rows[-1] == 999
    assert np.all(np.diff(rows) > 0)
    assert frame_steps(0, 10).size == 0


# --- files ---------------------------------------------------------------------------


def test_fixture_trial_is_a_success(trace):
    assert trace.result.success and trace.result.time == 211 and trace.result.finished_at == 7


@pytest.mark.slow
@pytest.mark.parametrize("ext, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_chart_files(tmp_path, capsys, ext, magic):
    out = tmp_path / f"chart{ext}"
    code, stdout, err = run(VIEW + ["--out", str(out)], capsys)
    assert code == 0 and err == ""
    assert "behaviour chart written to" in stdout and "success at time 211" in stdout
    data = out.read_bytes()
    assert data.startswith(magic) and len(data) > 10_000
    if ext == ".svg":
        text = data.decode()
        assert "complete at time 211" in text  # the completion mark is labelled
        assert "rule rvb" in text and "seed 2" in text  # the title
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary left


@pytest.mark.slow
def test_png_is_not_blank(tmp_path, trace):
    from PIL import Image

    out = render_view(trace, tmp_path / "c.png", "s1")
    img = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    assert img.shape[0] > 500 and img.shape[1] > 800
    assert img.std() > 20  # mostly white paper, but clearly drawn on
    # robot colours are present (not only greys)
    sat = img.max(axis=2) - img.min(axis=2)
    assert (sat > 100).mean() > 0.005


@pytest.mark.slow
def test_gif_animation(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "anim.gif"
    code, stdout, err = run(VIEW + ["--out", str(out), "--max-frames", "12"], capsys)
    assert code == 0 and err == "" and "animation written to" in stdout
    img = Image.open(out)
    assert img.n_frames == 12 and img.size[0] > 300
    assert out.stat().st_size > 10_000
    first = np.asarray(img.convert("RGB"), dtype=float)
    img.seek(11)
    last = np.asarray(img.convert("RGB"), dtype=float)
    assert first.std() > 10 and np.abs(first - last).mean() > 0.1  # robots moved


@pytest.mark.slow
def test_mp4_or_clear_error(tmp_path, capsys):
    from weaverbots.plotting.animation import find_ffmpeg

    out = tmp_path / "anim.mp4"
    code, stdout, err = run(VIEW + ["--out", str(out), "--max-frames", "10"], capsys)
    if find_ffmpeg() is None:
        assert code == 2 and err.startswith("error: out:") and "mp4 needs ffmpeg" in err
        assert not out.exists()
    else:
        assert code == 0, err
        data = out.read_bytes()
        assert data[4:8] == b"ftyp" and len(data) > 2_000


def test_mp4_without_ffmpeg_fails_before_the_run(tmp_path, capsys, monkeypatch):
    import weaverbots.plotting.animation as animation

    monkeypatch.setattr(animation, "find_ffmpeg", lambda: None)
    monkeypatch.setattr(wb.engines.reference, "trace_trial", None)  # a run would crash
    out = tmp_path / "anim.mp4"
    code, _, err = run(VIEW + ["--out", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("error: out:") and "mp4 needs ffmpeg" in err and "imageio-ffmpeg" in err
    assert list(tmp_path.iterdir()) == []


def _page_data(html: str) -> dict:
    m = re.search(r'<script id="weaverbots-data" type="application/json">(.*?)</script>', html, re.S)
    return json.loads(m.group(1))


def test_html_is_standalone_and_carries_the_trace(tmp_path, capsys, trace):
    out = tmp_path / "view.html"
    code, stdout, err = run(VIEW + ["--out", str(out)], capsys)
    assert code == 0 and err == "" and "animated view written to" in stdout
    html = out.read_text()
    # offline: nothing fetched from anywhere, no external scripts or styles
    assert "http://" not in html and "https://" not in html
    assert not re.search(r"""<(script|link|img|iframe)[^>]+(src|href)\s*=""", html, re.I)
    assert "@import" not in html and "url(" not in html
    for needle in ('id="scrubber"', 'type="range"', 'id="play"', 'id="step-fwd"', 'id="step-back"',
                   'id="speed"', "<canvas", "requestAnimationFrame", "window.weaverbotsView"):
        assert needle in html
    d = _page_data(html)
    T, R, N = trace.steps, 8, 15
    assert (d["steps"], d["robots"], d["objects"]) == (T, R, N)
    state = np.frombuffer(base64.b64decode(d["state"]), dtype="<u1").reshape(T, R)
    target = np.frombuffer(base64.b64decode(d["target"]["b64"]), dtype="<" + d["target"]["dtype"]).reshape(T, R)
    value = np.frombuffer(base64.b64decode(d["value"]), dtype="<f4").reshape(T, N)
    assert np.array_equal(state, trace.state) and np.array_equal(target, trace.target)
    assert np.allclose(value, trace.value)
    assert d["completion"] == {"step": 210, "time": 211, "target": 7, "robots": list(completion(trace).robots)}
    assert d["best"] == [7]


def test_view_of_a_trace_file(tmp_path, capsys, trace):
    path = tmp_path / "t.json"
    assert run(["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "8", "--seed", "2",
                "--trace", str(path)], capsys)[0] == 0
    out = tmp_path / "from_trace.html"
    code, stdout, err = run(["view", "--trace", str(path), "--out", str(out)], capsys)
    assert code == 0 and err == ""
    d = _page_data(out.read_text())
    assert d["completion"]["time"] == 211 and d["steps"] == trace.steps


# --- bad input -------------------------------------------------------------------------


def _one_error(code, out, err, *words):
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1
    for w in words:
        assert w in err


def test_bad_extension(tmp_path, capsys):
    out = tmp_path / "chart.jpg"
    _one_error(*run(VIEW + ["--out", str(out)], capsys), "out:", "chart.jpg", "'.jpg'", ".png", ".html", ".gif")
    assert not out.exists()


@pytest.mark.slow
def test_a_view_into_standard_output_or_a_pipe_names_its_format(tmp_path, capfdbinary):
    """``--out -`` (or a pipe) has no extension: ``--format`` names the view, the view alone goes to
    standard output and the lines saying so to standard error (mutation tried: printing them on the
    console of standard output puts text after the PNG's end: this fails)."""
    assert main(VIEW + ["--out", "-", "--format", "png"]) == 0
    out, err = capfdbinary.readouterr()
    assert out.startswith(b"\x89PNG") and out.endswith(b"IEND\xaeB`\x82")
    assert b"behaviour chart written to -" in err and b"success at time 211" in err
    # the same bytes as the file of that name
    assert main(VIEW + ["--out", str(tmp_path / "c.png")]) == 0
    capfdbinary.readouterr()
    assert (tmp_path / "c.png").read_bytes() == out
    fifo = tmp_path / "view.fifo"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    assert main(VIEW + ["--out", str(fifo), "--format", ".SVG"]) == 0
    assert reader.communicate(timeout=30)[0].startswith(b"<?xml") and stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.png", "view.fifo"]  # no temporary left


@pytest.mark.parametrize("out, fmt, words", [
    ("-", None, ["out:", "'-'", "'(none)'", "--format png|svg|pdf|html|gif|mp4"]),
    ("chart.png", "svg", ["format:", "'svg' disagrees", "'.png'", "allowed: png"]),
    ("chart", "jpg", ["format:", "'jpg' is not allowed", "png, svg, pdf, html, gif, mp4"]),
])
def test_a_format_that_cannot_be_written(tmp_path, capsys, out, fmt, words):
    args = VIEW + ["--out", out if out == "-" else str(tmp_path / out)] + (["--format", fmt] if fmt else [])
    _one_error(*run(args, capsys), *words)
    assert list(tmp_path.iterdir()) == []


def test_an_embodied_view_takes_its_own_formats(tmp_path, capsys):
    args = ["view", "--embodied", "--scenario", "s1", "--rule", "rvb", "--robots", "4"]
    _one_error(*run(args + ["--out", "-", "--format", "png"], capsys), "format:", "with --embodied",
               "allowed: html, gif, mp4")


def test_missing_folder(tmp_path, capsys):
    out = tmp_path / "nope" / "chart.png"
    _one_error(*run(VIEW + ["--out", str(out)], capsys), "out:", "does not exist")
    assert not out.parent.exists()


def test_directory_as_output(tmp_path, capsys):
    _one_error(*run(VIEW + ["--out", str(tmp_path)], capsys), "out:", "is a directory")


def test_an_output_that_cannot_be_written_is_refused_as_root_too(tmp_path, capsys):
    """A read-only chart (mode 0444) is refused before the run and left as it was,
    whoever runs it: for root, ``access()`` says yes to every file, so the
    check must read the mode (mutation tried: dropping the mode test from
    ``_io.check_output``, which lets root replace it: this fails). A path
    under a regular file cannot be written by anybody."""
    chart = tmp_path / "c.png"
    chart.write_bytes(b"my old chart")
    chart.chmod(0o444)
    try:
        _one_error(*run(VIEW + ["--out", str(chart)], capsys), "out:", "c.png", "is read-only")
        assert chart.read_bytes() == b"my old chart"
    finally:
        chart.chmod(0o644)
    _one_error(*run(VIEW + ["--out", str(chart / "c.png")], capsys), "out:", "cannot be used", "Not a directory")
    assert chart.read_bytes() == b"my old chart"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["c.png"]  # no temporary left behind


def test_trace_and_scenario_together(tmp_path, capsys):
    _one_error(*run(["view", "--trace", str(tmp_path / "t.json"), "--scenario", "s1",
                     "--out", str(tmp_path / "c.png")], capsys), "trace:", "--scenario")


def test_missing_scenario(tmp_path, capsys):
    _one_error(*run(["view", "--rule", "rvb", "--robots", "3", "--out", str(tmp_path / "c.png")], capsys),
               "scenario:", "--trace")


def test_bad_max_frames(tmp_path, capsys):
    _one_error(*run(VIEW + ["--out", str(tmp_path / "a.gif"), "--max-frames", "0"], capsys), "max-frames", "0")


@pytest.mark.slow
def test_failed_render_leaves_old_file_untouched(tmp_path, trace, monkeypatch):
    import weaverbots.plotting.animation as animation

    out = tmp_path / "anim.gif"
    out.write_bytes(b"old")
    real = animation.render_frames

    def broken(*args, **kwargs):
        frames = real(*args, **kwargs)
        yield next(frames)
        raise RuntimeError("renderer died")

    monkeypatch.setattr(animation, "render_frames", broken)
    with pytest.raises(RuntimeError):
        render_view(trace, out, max_frames=5)
    assert out.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["anim.gif"]


@pytest.mark.slow
def test_core_does_not_import_matplotlib():
    code = ("import sys, weaverbots, weaverbots.cli, weaverbots.plotting, weaverbots.tracefile; "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
