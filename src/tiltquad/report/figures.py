"""The paper's Figs. 2-14 re-drawn from our runs (matplotlib, Agg backend)."""

import numpy as np

from ..core.variants import colour, label

PANELS = {
    "position": (slice(0, 3), ("x [m]", "y [m]", "z [m]"), "xi"),
    "orientation": (slice(3, 6), ("phi [rad]", "theta [rad]", "psi [rad]"), "xi"),
    "joints": (slice(6, 8), ("q1 [rad]", "q2 [rad]"), "xi"),
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish_panels(plt, fig, axes, title, path):
    """Legend on the top panel, time label on the bottom one, title; save and close."""
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def state_figure(runs, kind, title, path):
    """Coordinates of ``kind`` ('position', 'orientation', 'joints') for each controller with the reference.

    ``runs`` maps controller ('bc', 'bstsmc') to a SimResult.
    """
    plt = _plt()
    cols, labels, _ = PANELS[kind]
    n = len(labels)
    fig, axes = plt.subplots(n, 1, figsize=(7, 1.9 * n + 0.6), sharex=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
        idx = range(8)[cols][i]
        ref_drawn = False
        for ctrl, res in runs.items():
            ax.plot(res.t, res.xi[:, idx], color=colour(ctrl), lw=1.1, label=label(ctrl))
            if not ref_drawn:
                ax.plot(res.t, res.x1d[:, idx], "k--", lw=0.9, label="reference")
                ref_drawn = True
        ax.set_ylabel(labels[i])
        ax.grid(alpha=0.3)
    _finish_panels(plt, fig, axes, title, path)


def input_figure(runs, signal, unit, title, path, scale=1.0):
    """One panel per actuator of ``signal`` ('w', 'alpha', 'tau'), controllers overlaid."""
    plt = _plt()
    first = next(iter(runs.values()))
    m = getattr(first, signal).shape[1]
    fig, axes = plt.subplots(m, 1, figsize=(7, 1.6 * m + 0.6), sharex=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
        for ctrl, res in runs.items():
            ax.plot(res.t, getattr(res, signal)[:, i] * scale, color=colour(ctrl), lw=0.9, label=label(ctrl))
        ax.set_ylabel(f"{signal}{i + 1} [{unit}]")
        ax.grid(alpha=0.3)
    _finish_panels(plt, fig, axes, title, path)


def path_figure(runs, tool_paths, target_path, title, path):
    """3-D path of the tool: the desired helix and the path flown under each controller.

    ``tool_paths`` maps controller to an array (N, 3) of tool positions in F_W;
    ``target_path`` is (N, 3). Drawn with altitude up (-z).
    """
    plt = _plt()
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(target_path[:, 0], target_path[:, 1], -target_path[:, 2], "k--", lw=1.0, label="desired")
    for ctrl, p in tool_paths.items():
        ax.plot(p[:, 0], p[:, 1], -p[:, 2], color=colour(ctrl), lw=1.0, label=label(ctrl))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("altitude -z [m]")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def error_figure(runs, title, path):
    """|e1| of each coordinate on a log scale, controllers overlaid (not in the paper; shows Table III's data)."""
    plt = _plt()
    from ..sim.result import COORDS

    fig, axes = plt.subplots(4, 2, figsize=(9, 7.5), sharex=True)
    for i, ax in enumerate(axes.T.ravel()):
        for ctrl, res in runs.items():
            ax.semilogy(res.t, np.abs(res.e1[:, i]) + 1e-12, color=colour(ctrl), lw=0.7, label=label(ctrl))
        ax.set_ylabel(f"|e1| {COORDS[i]}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def saturation_figure(runs, path):
    """One raster row per actuator (rotors, tilts, joints) per run: dark where its command is at a limit
    (the logged ``sat_w``, ``sat_alpha``, ``sat_tau``). ``runs`` maps a run name to a SimResult."""
    plt = _plt()

    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 1.2 + 1.1 * len(runs)), sharex=True, squeeze=False)
    for ax, (name, res) in zip(axes[:, 0], runs.items()):
        grid = np.hstack([res.sat_w, res.sat_alpha, res.sat_tau]).T.astype(float)
        ax.imshow(grid, aspect="auto", cmap="Greys", vmin=0, vmax=1, interpolation="nearest",
                  extent=(res.t[0], res.t[-1], grid.shape[0] - 0.5, -0.5))
        n = res.w.shape[1]
        ax.set_yticks(range(grid.shape[0]), [f"w{i + 1}" for i in range(n)] + [f"a{i + 1}" for i in range(n)] + ["tau1", "tau2"],
                      fontsize=6)
        ax.set_title(name, fontsize=8)
    axes[-1, 0].set_xlim(0.0, max(res.t[-1] for res in runs.values()))  # runs of different lengths share the axis
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
