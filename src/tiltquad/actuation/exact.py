"""The constrained allocation as an exact convex program, solved with Clarabel at every sample.

Python path only (a solver call per sample).
"""

from typing import Literal

import numpy as np

from ..numbers import PositiveReal
from .actuators import ActuatorModel
from .allocation import Allocator, PseudoInverse, _Strict


class ExactAllocation(Allocator):
    """Feasible ``(w, alpha)`` whose wrench is closest to the demand, as a convex program (Clarabel).

    Per rotor, ``v_i = (w_i^2 sin a_i, w_i^2 cos a_i)`` must satisfy ``|v_i| <= w_max^2`` (a
    second-order cone) and lie in the wedge ``alpha_min <= a_i <= alpha_max`` (two half-planes,
    for a range narrower than pi). The program minimises ``|W (A_c F_w - F_Q)|^2 + eps |F_w|^2``;
    the weights W (6,) say which wrench components to keep first (large) and which to give up.
    When the pseudo-inverse solution is feasible it is returned unchanged. ``w_min`` (a non-convex
    lower bound on the norm) is enforced by clipping afterwards.

    Parameters
    ----------
    actuation : Actuation
    actuators : tiltquad.robot.Actuators
    weights : array_like (6,)
        Weight of each wrench component [fx, fy, fz, mx, my, mz] (default: forces 1, torques 10).
    """

    class Config(_Strict):
        """The feasible commands whose wrench is closest to the demand (weighted), by a convex program."""

        method: Literal["constrained"] = "constrained"
        weights: tuple[PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal] = (
            1.0, 1.0, 1.0, 10.0, 10.0, 10.0)

    @classmethod
    def from_config(cls, config, actuation, actuators):
        return cls(actuation, actuators, config.weights)

    def __init__(self, actuation, actuators, weights=(1.0, 1.0, 1.0, 10.0, 10.0, 10.0)):
        self.actuation = actuation
        self.model = ActuatorModel(actuators, actuation.rotors.count)
        self.weights = np.asarray(weights, dtype=float)
        if self.weights.shape != (6,) or np.any(self.weights <= 0):
            raise ValueError(f"allocation.weights: need 6 positive weights, got {weights}")
        m = self.model
        if np.isfinite(m.a_lo) and m.a_hi - m.a_lo >= np.pi:
            raise ValueError("allocation: the constrained allocation needs a tilt range narrower than pi")
        self._pinv = PseudoInverse(actuation)
        self._build()

    def _build(self):
        from scipy import sparse

        A, W = self.actuation.A_c, np.diag(self.weights)
        n2 = A.shape[1]
        scale = np.linalg.norm(W @ A, 2) ** 2
        self.P = sparse.csc_matrix(2 * (A.T @ W @ W @ A) + 2e-12 * scale * np.eye(n2))
        self.WA = W @ A
        rows, b, cones = [], [], []
        import clarabel

        m = self.model
        n = self.actuation.rotors.count
        if np.isfinite(m.a_lo):
            # v = (s, c) = r (sin a, cos a) inside the wedge: cross(d(a_lo), v) >= 0 and cross(v, d(a_hi)) >= 0,
            # with cross(p, q) = p_s q_c - p_c q_s in the (s, c) plane... written as -G v <= 0.
            for i in range(n):
                for sign, a in ((1.0, m.a_lo), (-1.0, m.a_hi)):
                    row = np.zeros(n2)
                    # angle measured from the c axis towards the s axis: a = atan2(s, c)
                    row[2 * i] = -sign * np.cos(a)      # -( sin-component coefficient )
                    row[2 * i + 1] = sign * np.sin(a)
                    rows.append(row)
                    b.append(0.0)
            cones.append(clarabel.NonnegativeConeT(2 * n))
        if np.isfinite(m.w_hi):
            for i in range(n):
                for k in (None, 2 * i, 2 * i + 1):
                    row = np.zeros(n2)
                    if k is not None:
                        row[k] = -1.0
                    rows.append(row)
                    b.append(m.w_hi**2 if k is None else 0.0)
                cones.append(clarabel.SecondOrderConeT(3))
        self.G = sparse.csc_matrix(np.array(rows)) if rows else None
        self.h = np.array(b)
        self.cones = cones

    def feasible(self, w, alpha, tol=1e-9):
        """Whether rotor speeds ``w`` (n,) and tilts ``alpha`` (n,) meet the speed range's top and the tilt range."""
        m = self.model
        ok = np.all(w**2 <= m.w_hi**2 * (1 + tol))
        if np.isfinite(m.a_lo):
            ok &= np.all((alpha >= m.a_lo - tol) & (alpha <= m.a_hi + tol))
        return bool(ok)

    def allocate(self, wrench_B, w_now=None, alpha_now=None):
        """``(w (n,), alpha (n,))`` for the demanded body wrench ``F_Q`` (6,) (``w_now``, ``alpha_now``: unused)."""
        w, alpha = self._pinv.allocate(wrench_B)
        if self.G is not None and not self.feasible(w, alpha):
            import clarabel

            q = -2 * self.WA.T @ (self.weights * wrench_B)
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            sol = clarabel.DefaultSolver(self.P, q, self.G, self.h, self.cones, settings).solve()
            f_w = np.array(sol.x)
            s, c = f_w[0::2], f_w[1::2]
            w, alpha = np.sqrt(np.hypot(s, c)), np.arctan2(s, c)
        return np.clip(w, self.model.w_lo, self.model.w_hi), alpha
