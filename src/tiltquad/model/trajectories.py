"""Tool trajectories: the desired tool coordinates ``xi_e,d(t)`` (6,) with their derivatives.

:class:`HoverHelix` is Table II's; its values are one kernel (:func:`helix_into`) that the
Python class and the compiled IK both call. A new trajectory subclasses :class:`ToolTrajectory`.
"""

from abc import ABC, abstractmethod

import numpy as np

from ..core.kernel import kernel


class ToolTrajectory(ABC):
    """A desired tool trajectory ``xi_e,d(t)`` (6,) with its derivatives."""

    @abstractmethod
    def evaluate(self, t):
        """``(xi_e,d (6,), dxi_e,d (6,), ddxi_e,d (6,))`` at time ``t`` (s)."""


@kernel(inline=True)
def helix_into(prm, t, pos, vel, acc):
    """Table II at time ``t`` (s): tool coordinates, rates and accelerations (6,) into the outputs.

    ``prm = (c_x, c_y, r, z0, v_z, w, a_phi, a_theta, a_psi, w_a, t_start)`` (m, rad, s; see
    :class:`HoverHelix`); derivatives one-sided at ``t_start``.
    """
    cx, cy, r, z0, vz, w, a0, a1, a2, wa, t0 = prm
    if t < t0:
        pos[0], pos[1], pos[2] = cx + r, cy, z0
        for i in range(3, 6):
            pos[i] = 0.0
        for i in range(6):
            vel[i] = 0.0
            acc[i] = 0.0
        return
    tau = t - t0
    c, s = np.cos(w * tau), np.sin(w * tau)
    ca, sa = np.cos(wa * tau), np.sin(wa * tau)
    amp = (a0, a1, a2)
    pos[0], pos[1], pos[2] = cx + r * c, cy + r * s, z0 + vz * tau
    vel[0], vel[1], vel[2] = -r * w * s, r * w * c, vz
    acc[0], acc[1], acc[2] = -r * w * w * c, -r * w * w * s, 0.0
    for i in range(3):
        pos[3 + i] = amp[i] * sa
        vel[3 + i] = amp[i] * wa * ca
        acc[3 + i] = -amp[i] * wa * wa * sa


class HoverHelix(ToolTrajectory):
    """Table II: hover, then a climbing helix with a swinging tool attitude.

    For ``t < t_start`` the tool holds ``[c_x + r, c_y, z0, 0, 0, 0]``; after,
    with ``tau = t - t_start`` (docs/model.md: Table II writes t), position
    ``[c_x + r cos(w tau), c_y + r sin(w tau), z0 + v_z tau]`` and Euler angles
    ``a sin(w_a tau)``. Derivatives are one-sided at ``t_start`` (the
    reference velocity jumps there; no impulse is put into the acceleration).

    Parameters
    ----------
    center : (float, float)
        Helix axis (x, y) in F_W (m).
    radius : float
        r (m).
    z0 : float
        Start altitude coordinate (m, z down).
    climb_rate : float
        v_z = dz/dt (m/s; negative climbs).
    angular_rate : float
        w (rad/s).
    attitude_amplitude : (float, float, float)
        a for phi, theta, psi (rad).
    attitude_rate : float
        w_a (rad/s).
    t_start : float
        Hover time before the helix starts (s).
    """

    def __init__(self, center=(0.0, 0.0), radius=0.7, z0=-8.5, climb_rate=-0.2, angular_rate=np.pi / 5,
                 attitude_amplitude=(np.pi / 24, np.pi / 24, np.pi / 5), attitude_rate=np.pi / 5, t_start=2.5):
        self.center = np.asarray(center, dtype=float)
        self.attitude_amplitude = np.asarray(attitude_amplitude, dtype=float)
        if self.center.shape != (2,) or self.attitude_amplitude.shape != (3,):
            raise ValueError(f"reference: center needs 2 values and attitude_amplitude 3, got {self.center.shape} "
                             f"and {self.attitude_amplitude.shape}")
        self.radius = float(radius)
        self.z0 = float(z0)
        self.climb_rate = float(climb_rate)
        self.angular_rate = float(angular_rate)
        self.attitude_rate = float(attitude_rate)
        self.t_start = float(t_start)

    @property
    def params(self):
        """The parameters :func:`helix_into` reads (a tuple of 11 floats)."""
        a = self.attitude_amplitude
        return (float(self.center[0]), float(self.center[1]), self.radius, self.z0, self.climb_rate,
                self.angular_rate, float(a[0]), float(a[1]), float(a[2]), self.attitude_rate, self.t_start)

    def evaluate(self, t):
        pos, vel, acc = np.zeros(6), np.zeros(6), np.zeros(6)
        helix_into(self.params, float(t), pos, vel, acc)
        return pos, vel, acc
