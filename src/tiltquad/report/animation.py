"""3-D animation of a finished run (matplotlib): body, tilted rotors with thrust arrows, arm,
tool frame, reference path and trace, wind arrow and clock. GIF through Pillow, MP4 through
the ffmpeg that imageio-ffmpeg ships. Reads results only.

Plots use altitude up: a world point ``[x, y, z]`` (z down) is drawn at ``[x, y, -z]``.
"""

from dataclasses import dataclass

import numpy as np

from ..rotations import euler_to_matrix, rot_z

BODY_COLOR = "#000000"


def _plot(points):
    """World points (..., 3), z down, to plot coordinates (altitude up)."""
    out = np.array(points, dtype=float)
    out[..., 2] *= -1.0
    return out


def robot_of(result):
    """The :class:`~tiltquad.robot.Robot` a result was simulated with (Table I if not recorded)."""
    from ..robot import Robot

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
        Figure size (inches); with ``dpi`` it sets the frame size in pixels.
    """

    def __init__(self, result, robot=None, camera="follow", span=1.6, size=(6.4, 4.8), dpi=100):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        if camera not in ("follow", "fixed"):
            raise ValueError(f"camera: must be 'follow' or 'fixed', got {camera!r}")
        if result.samples < 1:
            raise ValueError("result: no samples to animate")
        self.result = result
        self.robot = robot or robot_of(result)
        self.camera, self.span = camera, float(span)
        self.fig = plt.figure(figsize=size, dpi=dpi)
        self.ax = self.fig.add_subplot(projection="3d")
        ax = self.ax
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("altitude [m]")
        ref = _plot(result.xi_ed[:, :3])
        ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=0.8, label="reference")
        (self.trace,) = ax.plot([], [], [], color="tab:red", lw=1.0, label="tool")
        n = self.robot.rotors.count
        self.arms = [ax.plot([], [], [], color="0.3", lw=2.0)[0] for _ in range(n)]
        self.discs = [ax.plot([], [], [], color="tab:blue", lw=1.0)[0] for _ in range(n)]
        self.thrusts = [ax.plot([], [], [], color="tab:orange", lw=1.5)[0] for _ in range(n)]
        (self.links,) = ax.plot([], [], [], color="tab:green", lw=2.5, marker="o", ms=3)
        self.tool = [ax.plot([], [], [], color=c, lw=1.2)[0] for c in ("r", "g", "b")]
        (self.wind,) = ax.plot([], [], [], color="tab:cyan", lw=1.5, label="wind")
        (self.center,) = ax.plot([], [], [], "o", color=BODY_COLOR, ms=6)
        self.clock = ax.text2D(0.02, 0.95, "", transform=ax.transAxes)
        ax.legend(loc="upper right", fontsize=7)
        if camera == "fixed":
            pts = np.vstack([_plot(result.xi[:, :3]), ref])
            lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
            mid, half = (lo + hi) / 2, (hi - lo).max() / 2
            self._limits(mid, half)
        hover = self.robot.hover_rotor_speed
        self.thrust_scale = 0.25 / max(hover * hover, 1e-9)  # hover thrust drawn 0.25 m long
        self.wind_scale = 0.1                                 # m per N

    def _limits(self, mid, half):
        self.ax.set_xlim(mid[0] - half, mid[0] + half)
        self.ax.set_ylim(mid[1] - half, mid[1] + half)
        self.ax.set_zlim(mid[2] - half, mid[2] + half)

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
        self._set(self.trace, _plot(res.xi_e[: k + 1, :3]))
        self.clock.set_text(f"t = {res.t[k]:6.2f} s")
        if self.camera == "follow":
            self._limits(_plot(c), self.span / 2)

    def frame_times(self, fps, speed, start=None, end=None):
        """Simulated times of the frames: every ``speed / fps`` s from ``start`` to ``end``."""
        t = self.result.t
        start = t[0] if start is None else start
        end = t[-1] if end is None else end
        if not (fps > 0 and speed > 0):
            raise ValueError(f"fps and speed must be > 0, got {fps} and {speed}")
        return np.arange(start, end + 1e-9, speed / fps)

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
        self.draw(k)
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def save(self, path, fps=15, speed=1.0, start=None, end=None):
        """Write the animation to ``path`` (.gif or .mp4); returns the number of frames."""
        from pathlib import Path

        from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

        times = self.frame_times(fps, speed, start, end)
        indices = [self.sample_at(t) for t in times]
        suffix = Path(path).suffix.lower()
        if suffix == ".gif":
            writer = PillowWriter(fps=fps)
        elif suffix == ".mp4":
            import matplotlib
            import imageio_ffmpeg

            matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
            writer = FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
        else:
            raise ValueError(f"out: the animation file must end in .gif or .mp4, got {path}")
        anim = FuncAnimation(self.fig, lambda i: self.draw(indices[i]), frames=len(indices), blit=False)
        anim.save(str(path), writer=writer)
        return len(indices)

    def close(self):
        import matplotlib.pyplot as plt

        plt.close(self.fig)


def animate(result, path, fps=15, speed=1.0, camera="follow", start=None, end=None, robot=None, size=(6.4, 4.8), dpi=100):
    """Render ``result`` to ``path`` (.gif or .mp4); returns the number of frames written."""
    anim = Animator(result, robot=robot, camera=camera, size=size, dpi=dpi)
    try:
        return anim.save(path, fps=fps, speed=speed, start=start, end=end)
    finally:
        anim.close()
