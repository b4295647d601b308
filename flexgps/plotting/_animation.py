"""Animations of the arm's motion: per frame both links, the desired path, the tip's trace, time.

Each frame draws the arm at one instant of the coupled model's fine grid (DESIGN §9; a
:class:`~flexgps.plotting._motion.Motion`): link 1 straight, link 2 bent by its deflection
w(x, t) at that instant (× ``exaggeration``, stated in the title when ≠ 1) over its undeformed
position, the desired path, the tip's trace so far, the obstacles and the time. Frames are taken
on the grid itself (the nearest instant to each frame time, no interpolation), ``fps`` frames per
second of animation at ``speed`` simulated seconds per second.

:func:`animate` returns a Matplotlib animation that renders inline in a notebook (as JavaScript
HTML); :func:`save_animation` writes a GIF (Pillow, no external program) or an MP4 (ffmpeg)
atomically. Figures are drawn on the Agg canvas, outside pyplot.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from flexgps import _checks as checks
from flexgps.plotting._motion import STATIONS, Motion, motion
from flexgps.plotting._obstacles import _draw_obstacles, _obstacle_shape

#: File types :func:`save_animation` writes.
SUFFIXES = (".gif", ".mp4")

#: Refuse animations longer than this many frames (a typo in ``speed`` or ``fps``).
MAX_FRAMES = 5000

#: Colours in a GIF's palette (one palette shared by every frame: no flicker, small deltas).
GIF_COLORS = 128


def check_output(path: str | os.PathLike) -> Path:
    """``path`` as a Path if an animation can be written there (suffix, ffmpeg for MP4).

    Raises:
      ValueError: an unsupported suffix, or ``.mp4`` without ffmpeg (one line, naming the file).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(
            f"cannot write an animation to {path.name!r}: the suffix must be "
            f"{' or '.join(SUFFIXES)}"
        )
    if suffix == ".mp4":
        from matplotlib.animation import writers

        if not writers.is_available("ffmpeg"):
            raise ValueError(
                f"cannot write {path.name}: MP4 needs ffmpeg, which is not installed "
                "(install ffmpeg, e.g. apt-get install ffmpeg, or write a .gif)"
            )
    return path


class _Frames:
    """The figure of an animation and the drawing of its frames (on the Agg canvas).

    Attributes:
      motion: the :class:`Motion` drawn; count: number of frames.
      times: (count,) the frame times, s (t_0 + j · speed / fps).
      indices: (count,) the grid instant drawn in each frame (nearest to its time).
      arms: (count, Nx + 2, 2) m, base, elbow and link 2's points per frame
        (:func:`flexgps.physics.kinematics.arm_polyline` with w × exaggeration).
      figure, artists: the figure and its data-carrying artists by gid.
    """

    def __init__(self, m: Motion, *, speed, fps, exaggeration, dpi, size):
        self.speed = checks.real(speed, "speed", positive=True, unit="simulated s per s")
        self.fps = checks.real(fps, "fps", positive=True, unit="frames per s")
        self.exaggeration = checks.real(exaggeration, "exaggeration", minimum=0.0)
        dpi = checks.real(dpi, "dpi", positive=True, maximum=1000.0)
        size = checks.real(size, "size", positive=True, maximum=50.0, unit="in")
        t = m.t
        step = self.speed / self.fps
        grid = float(t[1] - t[0])
        if step < grid * (1 - 1e-9):
            raise ValueError(
                f"speed {self.speed:g} at fps {self.fps:g} puts frames {step:.3g} s apart, closer "
                f"than the simulation's step {grid:.3g} s: lower fps or raise speed"
            )
        count = int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1
        if count > MAX_FRAMES:
            raise ValueError(
                f"speed {self.speed:g} at fps {self.fps:g} makes {count} frames of "
                f"{t[-1] - t[0]:g} s; at most {MAX_FRAMES}: raise speed or lower fps"
            )
        self.motion, self.count = m, count
        self.times = t[0] + step * np.arange(count)
        self.indices = np.clip(np.rint((self.times - t[0]) / grid).astype(int), 0, t.size - 1)
        self.decimals = max(2, math.ceil(-math.log10(step)) + 1)
        from flexgps.physics import kinematics

        k = self.indices
        w = self.exaggeration * m.w[k]
        self.arms = np.asarray(kinematics.arm_polyline(m.theta[k], m.x, w, m.L1), dtype=float)
        self.straight = np.asarray(
            kinematics.link_points(m.theta[k], m.x[[0, -1]], np.zeros((count, 2)), m.L1),
            dtype=float,
        )
        self.figure = Figure(figsize=(size, size), dpi=dpi, layout="constrained")
        FigureCanvasAgg(self.figure)
        self.artists = self._setup(self.figure.add_subplot())
        # Lay the figure out once (the constrained layout costs most of a frame's drawing),
        # then keep it: only data and the time text change between frames.
        self.figure.canvas.draw()
        self.figure.set_layout_engine("none")

    def _setup(self, ax) -> dict:
        m = self.motion
        _draw_obstacles(ax, m.obstacles)
        a = {}
        (a["desired"],) = ax.plot(*m.desired.T, "--", color="k", lw=1.0, label="desired path")
        ax.plot(*m.samples[:1].T, "o", color="tab:green", ms=6, gid="start", label="start")
        ax.plot(*m.samples[-1:].T, "*", color="tab:orange", ms=10, gid="goal", label="goal")
        (a["tip"],) = ax.plot([], [], "-", color="tab:red", lw=1.2, label="tip (coupled model)")
        (a["link2_rigid"],) = ax.plot([], [], ":", color="0.55", lw=1.0, label="link 2 undeformed")
        label = "arm" if self.exaggeration == 1 else f"arm (deflection ×{self.exaggeration:g})"
        (a["link1"],) = ax.plot([], [], "-", color="tab:blue", lw=3.0, solid_capstyle="round")
        (a["link2"],) = ax.plot([], [], "-", color="tab:blue", lw=2.0, label=label)
        (a["joints"],) = ax.plot([], [], "o", color="k", ms=4)
        ax.plot([0.0], [0.0], "ks", ms=7, gid="base")
        a["time"] = ax.text(
            0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize="medium",
            bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.9},
        )  # fmt: skip
        for gid, artist in a.items():
            artist.set_gid(gid)
        self._limits(ax)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        title = f"{m.name}: coupled model"
        if self.exaggeration != 1:
            title += f", deflection ×{self.exaggeration:g}"
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right", fontsize="x-small")
        return a

    def _limits(self, ax) -> None:
        """Fixed square limits around everything any frame draws (5 % margin)."""
        m = self.motion
        pts = [self.arms.reshape(-1, 2), m.desired, m.tip, m.samples, np.zeros((1, 2))]
        for o in m.obstacles:
            shape = _obstacle_shape(o)
            if shape["inflated"] is not None:
                pts.append(np.asarray(shape["inflated"], dtype=float))
            if shape["kind"] == "circle":
                c, r = shape["center"], shape["radius"]
                pts.append(np.stack([c - r, c + r]))
            else:
                pts.append(shape["vertices"])
        xy = np.concatenate([p[np.all(np.isfinite(p), axis=1)] for p in pts])
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        centre, half = (lo + hi) / 2, 0.55 * float(np.max(hi - lo)) or 0.1
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)

    def draw(self, j: int) -> list:
        """Set the artists to frame ``j`` (0 ≤ j < count); returns the artists changed."""
        j = checks.integer(j, "frame", minimum=0, maximum=self.count - 1)
        m, a, k = self.motion, self.artists, int(self.indices[j])
        arm = self.arms[j]
        a["link1"].set_data(arm[:2, 0], arm[:2, 1])
        a["link2"].set_data(arm[2:, 0], arm[2:, 1])
        a["link2_rigid"].set_data(*self.straight[j].T)
        a["joints"].set_data(arm[[1, -1], 0], arm[[1, -1], 1])
        a["tip"].set_data(m.tip[: k + 1, 0], m.tip[: k + 1, 1])
        held = "  (joints held)" if m.t[k] > m.t_end + 1e-9 * max(1.0, m.t_end) else ""
        a["time"].set_text(f"t = {m.t[k]:.{self.decimals}f} s{held}")
        return list(a.values())

    def rgb(self) -> np.ndarray:
        """(H, W, 3) uint8: the figure as drawn now."""
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[..., :3].copy()


class ArmAnimation(FuncAnimation):
    """A Matplotlib animation of the arm (:func:`animate`); in a notebook it renders inline.

    Shown as the last expression of a cell it renders as JavaScript HTML (``to_jshtml``) unless
    ``matplotlib.rcParams["animation.html"]`` asks for another format. ``anim.save(...)`` works as
    for any Matplotlib animation; :func:`save_animation` writes a file atomically.

    Attributes:
      motion: the :class:`~flexgps.plotting._motion.Motion` drawn; figure: its figure (Agg).
      count: the number of frames.
      times, indices: per frame, its time (s) and the grid instant it draws.
      arms: (frames, Nx + 2, 2) m, the drawn polyline per frame (base, elbow, link 2).
      artists: the data-carrying artists by gid (``"link1"``, ``"link2"``, ``"link2_rigid"``,
        ``"joints"``, ``"tip"``, ``"desired"``, ``"time"``).
    """

    def __init__(self, frames: _Frames):
        self._scene = frames
        super().__init__(
            frames.figure,
            frames.draw,
            frames=frames.count,
            interval=1000.0 / frames.fps,
            blit=False,
            cache_frame_data=False,
        )

    motion = property(lambda self: self._scene.motion)
    times = property(lambda self: self._scene.times)
    indices = property(lambda self: self._scene.indices)
    arms = property(lambda self: self._scene.arms)
    artists = property(lambda self: self._scene.artists)
    count = property(lambda self: self._scene.count)
    figure = property(lambda self: self._scene.figure)

    def show_frame(self, j: int) -> dict:
        """Draw frame ``j`` now (for a still or a test); returns :attr:`artists`."""
        self._scene.draw(j)
        return self.artists

    def _repr_html_(self):
        import matplotlib

        if matplotlib.rcParams["animation.html"] == "none":
            return self.to_jshtml()
        return super()._repr_html_()


def _frames(source, simulation, opts) -> _Frames:
    stations = checks.integer(opts.pop("stations", STATIONS), "stations", minimum=2)
    return _Frames(motion(source, simulation, stations=stations), **opts)


def animate(
    source,
    *,
    simulation=None,
    speed: float = 1.0,
    fps: float = 10.0,
    exaggeration: float = 1.0,
    dpi: float = 80.0,
    size: float = 6.0,
    stations: int = STATIONS,
) -> ArmAnimation:
    """The arm's motion under the coupled model as a Matplotlib animation.

    Args:
      source: a :class:`flexgps.Plan` (simulated here unless ``simulation`` is given) or a
        ``flexgps run`` output folder (``result.json``, ``trajectory.csv``, ``dynamics.csv``;
        read, not re-planned).
      simulation: ``flexgps.simulate(plan)`` when already computed.
      speed: simulated seconds per second of animation (> 0; 2 plays twice as fast).
      fps: frames per second of animation (> 0); frames = ⌊T_sim · fps / speed⌋ + 1.
      exaggeration: factor (≥ 0) on link 2's deflection as drawn (stated in the title).
      dpi, size: resolution and the square figure's side (in): frames of size·dpi pixels.
      stations: points along link 2 (≥ 2).

    Returns:
      :class:`ArmAnimation`. Render it (show it in a notebook, ``to_jshtml()``, ``save``) before
      it is deleted: Matplotlib warns about an animation deleted unrendered.
    """
    opts = dict(speed=speed, fps=fps, exaggeration=exaggeration, dpi=dpi, size=size)
    return ArmAnimation(_frames(source, simulation, {**opts, "stations": stations}))


def _write_gif(frames: _Frames, fh) -> None:
    from PIL import Image

    frames.draw(frames.count - 1)
    last = frames.rgb()
    frames.draw(0)
    first = frames.rgb()
    palette = Image.fromarray(np.concatenate([first, last], axis=1)).quantize(
        colors=GIF_COLORS, method=Image.Quantize.FASTOCTREE
    )

    def indexed(rgb):
        return Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE)

    images = [indexed(first)]
    for j in range(1, frames.count):
        frames.draw(j)
        images.append(indexed(frames.rgb()))
    images[0].save(
        fh,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=round(1000.0 / frames.fps),
        loop=0,
    )


def _write_mp4(frames: _Frames, path: Path) -> None:
    from matplotlib.animation import FFMpegWriter

    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mp4", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; results follow the umask (io.atomic_open)
    try:
        writer = FFMpegWriter(fps=frames.fps)
        with writer.saving(frames.figure, tmp, dpi=frames.figure.dpi):
            for j in range(frames.count):
                frames.draw(j)
                writer.grab_frame()
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def save_animation(
    source,
    path: str | os.PathLike,
    *,
    simulation=None,
    speed: float = 1.0,
    fps: float = 10.0,
    exaggeration: float = 1.0,
    dpi: float = 80.0,
    size: float = 6.0,
    stations: int = STATIONS,
) -> Path:
    """Write the animation of :func:`animate` to ``path``: ``.gif`` (Pillow) or ``.mp4`` (ffmpeg).

    The file is written atomically (a temporary sibling moved over ``path``); parent folders are
    created. A GIF has one palette of :data:`GIF_COLORS` colours for every frame and plays at
    ``fps`` (Pillow rounds the frame duration to whole milliseconds). Arguments as for
    :func:`animate`.

    Returns:
      ``path`` as a :class:`pathlib.Path`.

    Raises:
      ValueError: an unsupported suffix, ``.mp4`` without ffmpeg, bad options, or a source that
        is neither a plan nor a run folder (one line each).
    """
    path = check_output(path)
    opts = dict(speed=speed, fps=fps, exaggeration=exaggeration, dpi=dpi, size=size)
    frames = _frames(source, simulation, {**opts, "stations": stations})
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        if path.suffix.lower() == ".gif":
            from flexgps import io

            with io.atomic_open(path, "wb") as fh:
                _write_gif(frames, fh)
        else:
            _write_mp4(frames, path)
    finally:
        frames.figure.clear()
    return path
