"""The trial animation as a file for slides: GIF (Pillow) or MP4 (ffmpeg).

The same picture as the HTML view (:mod:`weaverbots.plotting.html`): the
working zone with the objects on its border, sized and coloured by state
unit; the lifted value of each object as a radial bar; the robots moving
between the centre and their objects (positions from
:func:`~weaverbots.plotting.trace_view.robot_positions`), lettered by state;
and below, every lifted object's value over time with a moving cursor.

Frame count: one frame per step when the trial fits in ``max_frames``
(default :data:`MAX_FRAMES`), otherwise evenly subsampled steps, always
ending with the last step (the completion, or the time limit). A GIF plays at
:data:`FPS` ``["gif"]`` frames per second, an MP4 at ``FPS["mp4"]``.

MP4 needs an ``ffmpeg`` program: the one on ``PATH``, else the one shipped in
the ``imageio-ffmpeg`` package (``pip install imageio-ffmpeg``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from . import style
from ._mpl import PlottingError, figure, output_file
from .trace_view import (best_objects, completion, frame_steps, object_angles, outcome_text,
                         robot_positions, value_scale, wait_slots)

#: Most frames written by default, per format (subsample longer trials).
MAX_FRAMES = {"gif": 240, "mp4": 900}
#: Frames per second, per format.
FPS = {"gif": 12, "mp4": 30}

_LETTERS = "-SFWB"
_BAR = 0.26  # longest value bar, in zone radii
_DPI = 100  # 600 x 640 px: sharp on a slide, a GIF of a few hundred kB to a few MB


def find_ffmpeg() -> str | None:
    """Path of an ffmpeg program: on PATH, else from ``imageio-ffmpeg``; None if neither."""
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except (RuntimeError, OSError):  # the package without its binary
        return None


def check_ffmpeg(path: str | Path) -> str:
    """The ffmpeg program for writing ``path`` (.mp4), or a :class:`PlottingError` saying how to get one."""
    exe = find_ffmpeg()
    if exe is None:
        raise PlottingError(
            f"out: {str(path)!r}: mp4 needs ffmpeg, which was not found; "
            "install it with: pip install imageio-ffmpeg (or put ffmpeg on PATH); "
            "or write .gif or .html instead")
    return exe


def _scene(trace, scenario: str | None):
    """Build the figure: static parts drawn normally, moving parts marked ``animated``.

    Returns the figure, the moving artists and ``update(t)``, which sets them
    to trace row ``t``.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    p = trace.params
    units = np.asarray(trace.state_units, dtype=float)
    n, T = units.size, trace.steps
    R = trace.state.shape[1]
    state = np.asarray(trace.state)
    X, Y = robot_positions(trace, wait_slots(trace))
    value = np.asarray(trace.value, dtype=float)
    best = set(best_objects(trace))
    done = completion(trace)
    ucol = style.unit_colors(units) if n else []
    rcol = style.robot_colors(R)
    umax = units.max() if n else 1.0
    vscale, _ = value_scale(trace)
    ang = object_angles(n)
    c, s = np.cos(ang), np.sin(ang)

    fig = figure(style.ANIMATION_SIZE, dpi=_DPI, layout="constrained")
    gs = fig.add_gridspec(2, 1, height_ratios=[5, 1])
    ax = fig.add_subplot(gs[0])
    axt = fig.add_subplot(gs[1])
    lim = 1 + _BAR + 0.32
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.add_patch(Circle((0, 0), 1.0, fc="#f4f7fb", ec="#b8c4d6", lw=1.2, zorder=0))

    obj_r = 0.075 * np.sqrt(units / umax) if n else units
    for k in range(n):
        ax.add_patch(Circle((c[k], s[k]), obj_r[k], fc=ucol[k], ec=style.BEST_COLOR if k in best else "none",
                            lw=2.5 if k in best else 0, zorder=3))
        lr = 1 + _BAR + 0.16
        ax.text(lr * c[k], lr * s[k], f"{k} (U{style.fmt_unit(units[k])})", ha="center", va="center",
                fontsize=7, color="#8a6a00" if k in best else "#555555",
                fontweight="bold" if k in best else "normal")
    title = f"{scenario} · " if scenario else ""
    ax.set_title(f"{title}rule {p.rule} · {R} robots · seed {trace.seed} · trial {trace.trial}\n"
                 f"{outcome_text(trace)}", fontsize=8)

    # Timeline: every lifted object's value, the completion, and a cursor.
    x = np.arange(T)
    for k in sorted(range(n), key=lambda k: (k in best, units[k])):
        if T and value[:, k].max() > 0:
            axt.plot(x, value[:, k], drawstyle="steps-post", lw=1.6 if k in best else 0.8,
                     color=style.BEST_COLOR if k in best else ucol[k])
    if done is not None:
        axt.axvline(done.step, color=style.COMPLETE_COLOR, ls="--", lw=1)
    axt.set_xlim(0, max(T - 1, 1))
    axt.set_ylim(0, vscale * 1.1)
    axt.tick_params(labelsize=6)
    axt.set_ylabel("$V_i$", fontsize=7)
    axt.set_xlabel("step", fontsize=7)

    # The moving parts; animated=True keeps them out of the static background.
    bars = LineCollection([], linewidths=6, colors=[style.BEST_COLOR if k in best else ucol[k] for k in range(n)],
                          capstyle="butt", zorder=2, animated=True)
    ax.add_collection(bars)
    big = R <= 30
    dots = ax.scatter(np.zeros(R), np.zeros(R), s=80 if big else 22, c=rcol, edgecolors="white",
                      linewidths=0.8, zorder=5, animated=True)
    letters = [ax.text(0, 0, "", ha="center", va="center", fontsize=6, color=style.text_on(rcol[r]),
                       fontweight="bold", zorder=6, animated=True) for r in range(R)] if big else []
    head = ax.text(-lim, lim, "", ha="left", va="top", fontsize=9, color="#333333", animated=True)
    banner = ax.text(lim, lim, "", ha="right", va="top", fontsize=9, color=style.COMPLETE_COLOR,
                     fontweight="bold", animated=True)
    cursor = axt.axvline(0, color="#222222", lw=1, animated=True)

    waiting = state == 3
    edge_w = np.where(waiting, 1.6, 0.8)
    edge_c = np.where(waiting[..., None], np.array([0.13, 0.13, 0.13, 1.0]), np.array([1.0, 1.0, 1.0, 1.0]))

    def update(t: int) -> None:
        ok = ~np.isnan(X[t])
        # robots not yet released are parked outside the view
        dots.set_offsets(np.column_stack([np.where(ok, X[t], 9.0), np.where(ok, Y[t], 9.0)]))
        dots.set_linewidths(edge_w[t])
        dots.set_edgecolors(edge_c[t])
        for r, txt in enumerate(letters):
            txt.set_position((X[t, r], Y[t, r]) if ok[r] else (9.0, 9.0))
            txt.set_text(_LETTERS[state[t, r]] if ok[r] else "")
        a = 1 + obj_r
        b = a + _BAR * value[t] / vscale
        bars.set_segments([[(a[k] * c[k], a[k] * s[k]), (b[k] * c[k], b[k] * s[k])] for k in range(n)])
        off = int((state[t] == 0).sum())
        head.set_text(f"step {t} / {T - 1}" + (f"\n{off} not yet released" if off else ""))
        banner.set_text(f"complete at step {done.step}\n(time {done.time})" if done and t >= done.step else "")
        cursor.set_xdata([t, t])

    moving = [bars, dots, *letters, head, banner, cursor]
    return fig, moving, update


def render_frames(trace, scenario: str | None = None, max_frames: int = MAX_FRAMES["gif"]):
    """Yield the animation's frames as RGB uint8 arrays (height, width, 3).

    The static scene (zone, objects, labels, value curves) is drawn once; each
    frame restores it and draws only the moving artists (blitting), which is
    many times faster than redrawing the figure per frame.
    """
    fig, moving, update = _scene(trace, scenario)
    rows = frame_steps(trace.steps, max_frames)
    canvas = fig.canvas
    canvas.draw()
    fig.set_layout_engine("none")  # laid out once; never again per frame
    background = canvas.copy_from_bbox(fig.bbox)
    for t in rows:
        update(int(t))
        canvas.restore_region(background)
        for artist in moving:
            fig.draw_artist(artist)
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_animation(trace, path: str | Path, scenario: str | None = None, max_frames: int | None = None,
                   fps: int | None = None, render=None, fmt: str | None = None) -> Path:
    """Write the animation of ``trace`` to ``path`` (.gif or .mp4, or as ``fmt`` says), atomically.

    Parameters
    ----------
    max_frames : int, optional
        At most this many frames (default :data:`MAX_FRAMES` for the format);
        longer trials are subsampled evenly, keeping the last step.
    fps : int, optional
        Frames per second (default :data:`FPS` for the format).
    render : callable, optional
        ``render(trace, scenario, max_frames)`` yielding the frames (default
        :func:`render_frames`; the embodied trial's view has its own).
    fmt : str, optional
        ``"gif"`` or ``"mp4"``, for an output whose name has no extension
        (:func:`weaverbots.plotting.render.view_format`).
    """
    from ._formats import ANIMATION_FORMATS, view_format

    p = Path(path)
    kind = view_format(p, fmt, ANIMATION_FORMATS).lstrip(".")
    ffmpeg = check_ffmpeg(p) if kind == "mp4" else None
    max_frames = MAX_FRAMES[kind] if max_frames is None else max_frames
    fps = FPS[kind] if fps is None else fps
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 1:
        raise PlottingError(f"max_frames: {max_frames!r} is not allowed; allowed: an integer >= 1")
    if isinstance(fps, bool) or not isinstance(fps, int) or fps < 1:
        raise PlottingError(f"fps: {fps!r} is not allowed; allowed: an integer >= 1")
    frames = (render or render_frames)(trace, scenario, max_frames)
    with output_file(p) as tmp:
        if kind == "gif":
            _write_gif(frames, tmp, fps)
        else:
            _write_mp4(frames, tmp, fps, ffmpeg)
    return p


def _write_gif(frames, path: Path, fps: int) -> None:
    from PIL import Image

    # Palette images (a few hundred kB each) rather than RGB keep memory small.
    images = [Image.fromarray(f).quantize(colors=128, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
              for f in frames]
    if not images:
        raise PlottingError("out: the trace has no steps to animate")
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0, disposal=1)


def _write_mp4(frames, path: Path, fps: int, ffmpeg: str) -> None:
    import subprocess

    proc = None
    try:
        for f in frames:
            if proc is None:
                h, w = f.shape[:2]
                proc = subprocess.Popen(
                    [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
                     "-s", f"{w}x{h}", "-r", str(fps), "-i", "-",
                     # yuv420p needs even sizes; it is what slide software plays
                     "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p",
                     "-movflags", "+faststart", "-f", "mp4", str(path)],
                    stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            proc.stdin.write(f.tobytes())
        if proc is None:
            raise PlottingError("out: the trace has no steps to animate")
        proc.stdin.close()
        err = proc.stderr.read().decode("utf-8", "replace")
        if proc.wait() != 0:
            raise PlottingError(f"out: ffmpeg ({ffmpeg}) failed: {' '.join(err.split())[:300]}")
    except BrokenPipeError:
        err = proc.stderr.read().decode("utf-8", "replace") if proc else ""
        raise PlottingError(f"out: ffmpeg ({ffmpeg}) failed: {' '.join(err.split())[:300]}") from None
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()


