"""3-D animation of a finished run (matplotlib): body, tilted rotors with thrust arrows, arm,
tool frame, reference path and trace, wind arrow and clock, each named in a legend. GIF through
Pillow (one fixed palette, so colours do not flicker; frame durations that keep the stated frame
rate exactly), MP4 through the ffmpeg that imageio-ffmpeg ships. Frames are drawn on several
worker processes when asked (``jobs``); the file is the same either way. Reads results only.

Plots use altitude up: a world point ``[x, y, z]`` (z down) is drawn at ``[x, y, -z]``.
"""

from dataclasses import dataclass

import numpy as np

from ..core.rotations import euler_to_matrix, rot_z

#: (label, colour) of each drawn element, in legend order.
ELEMENTS = {
    "reference": ("reference path of the tool", "k"),
    "trace": ("tool path flown", "tab:red"),
    "center": ("body centre", "#000000"),
    "arms": ("body and rotor arms", "0.3"),
    "discs": ("rotor discs (tilted)", "tab:blue"),
    "thrusts": ("thrust (hover thrust = 0.25 m)", "tab:orange"),
    "links": ("arm links and joints", "tab:green"),
    "tool": ("tool frame x, y, z (0.1 m)", ("r", "g", "b")),
    "wind": ("wind force (0.1 m per N)", "tab:cyan"),
}
#: Points of a path drawn per frame at most (a 22.5 s run logs 22,501).
PATH_POINTS = 1500
GRID_M = 0.4  # m, the squares of the follow camera's grid
CHUNK = 8  # frames a worker draws per task


def _plot(points):
    """World points (..., 3), z down, to plot coordinates (altitude up)."""
    out = np.array(points, dtype=float)
    out[..., 2] *= -1.0
    return out


#: The signals an animation draws (a result lacking one is refused before any frame).
SIGNALS_DRAWN = ("t", "xi", "xi_e", "xi_ed", "alpha", "w", "wind")


def robot_of(result):
    """The :class:`~tiltquad.model.robot.Robot` a result was simulated with (Table I if not recorded)."""
    from ..model.robot import Robot

    desc = result.meta.get("robot")
    return Robot(**desc) if desc else Robot()


@dataclass
class VehicleGeometry:
    """World points of the vehicle at one sample (z down), from the robot and the logged state."""

    center: np.ndarray      # (3,)
    rotors: np.ndarray      # (n, 3)
    normals: np.ndarray     # (n, 3) thrust directions
    joints: np.ndarray      # (3, 3): arm base, end of link 1, tip
    tool_axes: np.ndarray   # (3, 3): rows are the tool frame's x, y, z axes in F_W


def vehicle_geometry(robot, xi, alpha, xi_e):
    """Where the parts of the vehicle are for coordinates ``xi`` (8,), tilts ``alpha`` (n,) and tool ``xi_e`` (6,)."""
    R = euler_to_matrix(xi[3:6])
    p = np.asarray(xi[:3], dtype=float)
    rot = robot.rotors
    rotors, normals = [], []
    for g, a in zip(rot.azimuth, alpha):
        rotors.append(p + R @ (rot.arm_length * np.array([np.cos(g), np.sin(g), 0.0])))
        t = np.array([-np.sin(g), np.cos(g), 0.0])
        normals.append(R @ (np.sin(a) * t - np.cos(a) * np.array([0.0, 0.0, 1.0])))
    arm = robot.arm
    base = p + R @ np.array(arm.base_position)
    d1 = R @ arm.R_B0 @ rot_z(xi[6]) @ np.array([arm.link1.length, 0.0, 0.0])
    d2 = R @ arm.R_B0 @ rot_z(xi[6] + xi[7]) @ np.array([arm.link2.length, 0.0, 0.0])
    joints = np.array([base, base + d1, base + d1 + d2])
    tool_axes = euler_to_matrix(xi_e[3:6]).T
    return VehicleGeometry(p, np.array(rotors), np.array(normals), joints, tool_axes)


def _inside(points, lo, hi):
    """``points`` (n, 3) with those outside the box [lo, hi] set to NaN (mplot3d does not clip lines)."""
    out = np.array(points, dtype=float)
    out[~np.all((out >= lo) & (out <= hi), axis=1)] = np.nan
    return out


class Animator:
    """Draws one run frame by frame.

    Parameters
    ----------
    result : SimResult
    robot : Robot, optional
        Default: the robot recorded in the result.
    camera : {'follow', 'fixed'}
        'follow' keeps the vehicle in the middle of a box ``span`` m wide;
        'fixed' shows the whole run.
    span : float
        Width of the followed box (m).
    size : (float, float)
        Figure size (inches); with ``dpi`` it sets the frame size in pixels (default 800 x 600).
    title : str, optional
        Above the plot (default: the run's scenario and controller, as recorded).
    """

    def __init__(self, result, robot=None, camera="follow", span=1.6, size=(8.0, 6.0), dpi=100, title=None):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator, MultipleLocator

        if camera not in ("follow", "fixed"):
            raise ValueError(f"camera: must be 'follow' or 'fixed', got {camera!r}")
        if result.samples < 1:
            raise ValueError("result: no samples to animate")
        self.result = result
        self.robot = robot or robot_of(result)
        self.camera, self.span = camera, float(span)
        self.fig = plt.figure(figsize=size, dpi=dpi)
        self.ax = self.fig.add_axes((0.0, 0.02, 0.70, 0.90), projection="3d")
        ax = self.ax
        for axis, label in ((ax.xaxis, "x [m]"), (ax.yaxis, "y [m]"), (ax.zaxis, "altitude [m]")):
            # fixed: three labelled ticks; follow: a grid of GRID_M squares (its numbers would change every frame)
            axis.set_major_locator(MaxNLocator(3) if camera == "fixed" else MultipleLocator(GRID_M))
            axis.set_label_text(label, fontsize=8)
        ax.tick_params(labelsize=7)
        if camera == "follow":
            ax.set_xticklabels([])
            ax.set_yticklabels([])
            ax.set_zticklabels([])
        stride = max(1, result.samples // PATH_POINTS)
        self._stride = stride
        self._ref = _plot(result.xi_ed[::stride, :3])
        self._path = _plot(result.xi_e[:, :3])
        color = {k: c for k, (_, c) in ELEMENTS.items()}
        (self.reference,) = ax.plot([], [], [], "--", color=color["reference"], lw=0.8)
        (self.trace,) = ax.plot([], [], [], color=color["trace"], lw=1.0)
        n = self.robot.rotors.count
        self.arms = [ax.plot([], [], [], color=color["arms"], lw=2.0)[0] for _ in range(n)]
        self.discs = [ax.plot([], [], [], color=color["discs"], lw=1.0)[0] for _ in range(n)]
        self.thrusts = [ax.plot([], [], [], color=color["thrusts"], lw=1.5)[0] for _ in range(n)]
        (self.links,) = ax.plot([], [], [], color=color["links"], lw=2.5, marker="o", ms=3)
        self.tool = [ax.plot([], [], [], color=c, lw=1.2)[0] for c in color["tool"]]
        (self.wind,) = ax.plot([], [], [], color=color["wind"], lw=1.5)
        (self.center,) = ax.plot([], [], [], "o", color=color["center"], ms=6)
        self.clock = self.fig.text(0.72, 0.12, "", fontsize=10, family="monospace")
        self.fig.suptitle(title if title is not None else self._title(), fontsize=10)
        self._legend()
        if camera == "fixed":
            pts = np.vstack([_plot(result.xi[:, :3]), self._ref])
            lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
            mid, half = (lo + hi) / 2, (hi - lo).max() / 2
            self._limits(mid, half)
        hover = self.robot.hover_rotor_speed
        self.thrust_scale = 0.25 / max(hover * hover, 1e-9)  # hover thrust drawn 0.25 m long
        self.wind_scale = 0.1                                 # m per N
        self._background = None

    def _static(self):
        """The figure without the plot and the clock (title, legend), drawn once and reused by every frame."""
        self.ax.set_visible(False)
        self.clock.set_visible(False)
        self.fig.canvas.draw()
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        self.ax.set_visible(True)
        self.clock.set_visible(True)

    def _title(self):
        meta = self.result.meta
        parts = [str(meta[k]) for k in ("scenario", "controller") if meta.get(k)]
        return " / ".join(parts) if parts else "tiltquad run"

    def _legend(self):
        from matplotlib.legend_handler import HandlerTuple
        from matplotlib.lines import Line2D

        handles, labels = [], []
        for key, (label, color) in ELEMENTS.items():
            style = {"reference": dict(ls="--", lw=0.8), "center": dict(ls="", marker="o", ms=6),
                     "links": dict(lw=2.5, marker="o", ms=3)}.get(key, dict(lw=1.5))
            if isinstance(color, tuple):
                handles.append(tuple(Line2D([], [], color=c, **style) for c in color))
            else:
                handles.append(Line2D([], [], color=color, **style))
            labels.append(label)
        self.fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(0.70, 0.90), fontsize=8, frameon=False,
                        handler_map={tuple: HandlerTuple(ndivide=None)}, handlelength=2.5)

    def _limits(self, mid, half):
        self.ax.set_xlim(mid[0] - half, mid[0] + half)
        self.ax.set_ylim(mid[1] - half, mid[1] + half)
        self.ax.set_zlim(mid[2] - half, mid[2] + half)
        self._box = (np.asarray(mid) - half, np.asarray(mid) + half)

    @staticmethod
    def _set(line, pts):
        pts = np.atleast_2d(pts)
        line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])

    def sample_at(self, t):
        """Index of the sample nearest to time ``t`` (s)."""
        return int(np.clip(np.searchsorted(self.result.t, t - 1e-12), 0, self.result.samples - 1))

    def draw(self, k):
        """Update every artist to sample ``k``."""
        res, L = self.result, self.robot.rotors.arm_length
        geo = vehicle_geometry(self.robot, res.xi[k], res.alpha[k], res.xi_e[k])
        c = geo.center
        if self.camera == "follow":
            self._limits(_plot(c), self.span / 2)
        lo, hi = self._box
        for i in range(len(self.arms)):
            self._set(self.arms[i], _plot([c, geo.rotors[i]]))
            n = geo.normals[i]
            u = np.cross(n, [1.0, 0.0, 0.0])
            if np.linalg.norm(u) < 1e-6:
                u = np.cross(n, [0.0, 1.0, 0.0])
            u /= np.linalg.norm(u)
            v = np.cross(n, u)
            ang = np.linspace(0, 2 * np.pi, 25)
            disc = geo.rotors[i] + 0.3 * L * (np.outer(np.cos(ang), u) + np.outer(np.sin(ang), v))
            self._set(self.discs[i], _plot(disc))
            length = self.thrust_scale * res.w[k, i] ** 2
            self._set(self.thrusts[i], _plot([geo.rotors[i], geo.rotors[i] + length * n]))
        self._set(self.links, _plot(geo.joints))
        for axis, line in zip(geo.tool_axes, self.tool):
            self._set(line, _plot([geo.joints[-1], geo.joints[-1] + 0.1 * axis]))
        self._set(self.wind, _plot([c, c + self.wind_scale * res.wind[k]]))
        self._set(self.center, _plot([c]))
        self._set(self.reference, _inside(self._ref, lo, hi))
        flown = np.vstack([self._path[: k + 1: self._stride], self._path[k: k + 1]])
        self._set(self.trace, _inside(flown, lo, hi))
        w = res.wind[k]
        grid = f"\ngrid {GRID_M:g} m" if self.camera == "follow" else ""
        self.clock.set_text(f"t = {res.t[k]:6.2f} s\n|wind| = {np.linalg.norm(w):5.2f} N{grid}")

    def frame_times(self, fps, speed, start=None, end=None):
        """Simulated times of the frames: every ``speed / fps`` s from ``start`` to ``end``."""
        t = self.result.t
        return frame_times(t[0] if start is None else start, t[-1] if end is None else end, fps, speed)

    def project(self, k, point):
        """Pixel (column, row from the top) where world point ``point`` (3,) appears in the frame of sample ``k``."""
        from mpl_toolkits.mplot3d import proj3d

        self.draw(k)
        self.fig.canvas.draw()
        x, y, z = _plot(point)
        px, py, _ = proj3d.proj_transform(x, y, z, self.ax.get_proj())
        col, row = self.ax.transData.transform((px, py))
        height = self.fig.canvas.get_width_height()[1]
        return col, height - row

    def frame(self, k):
        """The frame of sample ``k`` as an RGB array (rows, columns, 3)."""
        if self._background is None:
            self._static()
        self.draw(k)
        canvas = self.fig.canvas
        canvas.restore_region(self._background)
        self.fig.draw_artist(self.ax)
        self.fig.draw_artist(self.clock)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self):
        import matplotlib.pyplot as plt

        plt.close(self.fig)


#: The most frames per second of a file (GIF's frames last at least 10 ms) and frames in one animation.
MAX_FPS, MAX_FRAMES = 100.0, 20_000


def frame_count(start, end, fps, speed):
    """How many frames :func:`frame_times` gives (computed without making them)."""
    return int(np.floor((end - start) * fps / speed + 1e-9)) + 1 if end >= start else 0


def frame_times(start, end, fps, speed):
    """Simulated times of the frames: every ``speed / fps`` s from ``start`` to ``end`` (s); ValueError
    for an fps outside (0, :data:`MAX_FPS`], a speed <= 0 or more than :data:`MAX_FRAMES` frames (checked
    before any is made)."""
    if not (np.isfinite(fps) and 0 < fps <= MAX_FPS and np.isfinite(speed) and speed > 0):
        raise ValueError(f"fps must be in (0, {MAX_FPS:g}] and speed > 0, got {fps} and {speed}")
    n = frame_count(start, end, fps, speed)
    if n > MAX_FRAMES:
        raise ValueError(f"{n} frames ({end - start:g} s at {fps:g} fps and {speed:g}x speed) is more than "
                         f"{MAX_FRAMES}: lower --fps, raise --speed or shorten --start/--end")
    return np.arange(start, end + 1e-9, speed / fps)


def gif_durations(n, fps):
    """Frame durations (ms, multiples of 10: GIF counts hundredths) whose running sum stays within
    5 ms of ``i / fps``: 15 fps plays at 15 fps (70, 70, 60 ms ...), not at the 16.7 of 60 ms frames."""
    edges = np.round(np.arange(n + 1) * 100.0 / fps).astype(int)
    return [int(10 * max(1, d)) for d in np.diff(edges)]


def _palette_image(first):
    """A fixed 255-colour palette for the whole GIF: the first frame's colours and every drawn
    colour blended toward white (anti-aliased edges), so that no frame needs a palette of its own."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    colors = []
    for _, c in ELEMENTS.values():
        colors += [to_rgb(x) for x in (c if isinstance(c, tuple) else (c,))]
    blend = np.linspace(0.0, 1.0, 16)[:, None]
    swatch = (255 * np.vstack([(1 - blend) * np.array(c) + blend for c in colors])).astype(np.uint8)  # (m, 3)
    width = first.shape[1]
    strip = np.full((8, width, 3), 255, np.uint8)  # 8 rows of swatches under the frame
    m = min(width, len(swatch))
    strip[:, :m] = swatch[None, :m]
    mosaic = np.vstack([first, strip])
    return Image.fromarray(mosaic).quantize(colors=255, method=Image.Quantize.MEDIANCUT)


_WORKER = {}


def _worker_setup(result, options):
    _WORKER["animator"] = Animator(result, **options)


def _worker_frames(indices):
    anim = _WORKER["animator"]
    return [anim.frame(k) for k in indices]


def _frames(result, indices, options, jobs):
    """Yield the RGB frames of samples ``indices`` in order, drawn here or on ``jobs`` processes."""
    from ..core.parallel import TaskRunner

    chunks = [indices[i: i + CHUNK] for i in range(0, len(indices), CHUNK)]
    jobs = max(1, min(int(jobs), len(chunks)))
    if jobs == 1:
        anim = Animator(result, **options)
        try:
            for k in indices:
                yield anim.frame(k)
        finally:
            anim.close()
        return
    done, next_chunk = {}, 0
    with TaskRunner(jobs=jobs, window=2 * jobs, setup=_worker_setup, setup_args=(result, options)) as runner:
        runner.submit_from((i, _worker_frames, (chunk,)) for i, chunk in enumerate(chunks))
        for i, frames in runner.results():
            done[i] = frames
            while next_chunk in done:
                yield from done.pop(next_chunk)
                next_chunk += 1


def animate(result, path, fps=15, speed=1.0, camera="follow", start=None, end=None, robot=None,
            size=(8.0, 6.0), dpi=100, jobs=1, title=None, label=None):
    """Render ``result`` to ``path`` (.gif or .mp4); returns the number of frames written.

    ``fps`` frames per second of the file, ``speed`` simulated seconds per second of video,
    ``start``/``end`` the simulated times shown (s), ``size`` in inches at ``dpi`` (800 x 600
    by default), ``jobs`` processes drawing frames, ``label`` the name its progress bar shows
    (default: the file's).
    """
    from pathlib import Path

    from ..core.progress import bar

    suffix = Path(path).suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"out: the animation file must end in .gif or .mp4, got {path}")
    t = result.t
    times = frame_times(t[0] if start is None else start, t[-1] if end is None else end, fps, speed)
    indices = [int(np.clip(np.searchsorted(t, x - 1e-12), 0, result.samples - 1)) for x in times]
    if not indices:
        raise ValueError(f"start/end: no frame between {start} and {end} s")
    options = dict(robot=robot, camera=camera, size=size, dpi=dpi, title=title)
    progress = bar(len(indices), f"animation {label or Path(path).name}", unit="frame")
    frames = _frames(result, indices, options, jobs)
    try:
        if suffix == ".gif":
            _write_gif(path, frames, fps, len(indices), progress)
        else:
            _write_mp4(path, frames, fps, progress)
    finally:
        frames.close()
        progress.close()
    return len(indices)


def _write_gif(path, frames, fps, n, progress):
    from PIL import Image

    palette, images = None, []
    for rgb in frames:
        if palette is None:
            palette = _palette_image(rgb)
        images.append(Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE))
        progress.update(1)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=gif_durations(n, fps),
                   loop=0, optimize=False, disposal=1)


def _write_mp4(path, frames, fps, progress):
    import imageio_ffmpeg

    writer = None
    try:
        for rgb in frames:
            if writer is None:
                h, w = rgb.shape[:2]
                writer = imageio_ffmpeg.write_frames(str(path), (w, h), fps=fps, codec="libx264", pix_fmt_in="rgb24",
                                                     pix_fmt_out="yuv420p", macro_block_size=2, ffmpeg_log_level="error",
                                                     output_params=["-f", "mp4"])
                writer.send(None)
            writer.send(np.ascontiguousarray(rgb))
            progress.update(1)
    finally:
        if writer is not None:
            writer.close()
