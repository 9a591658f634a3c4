"""The constrained allocation's program solved exactly: the true speed disk as a second-order cone (Clarabel).

The reference for :class:`~tiltquad.actuation.constrained.ConstrainedAllocation`: the same
objective, the same tilt arc (tilt range and rate wedge) and the same minimum-speed half-plane,
but ``|v_i| <= w_max^2`` as a cone instead of a polygon. Python path only: a solver call per
sample (``[allocation] method = "exact"``).
"""

from typing import Literal, Optional

import numpy as np

from ..core.numbers import NonNegativeReal, PositiveReal
from .allocation import Allocator, PseudoInverse, _Strict, pinv_pair
from .constrained import PARAMS, ConstrainedAllocation, _within, rotor_arc


class ExactAllocation(Allocator):
    """Feasible ``(w, alpha)`` whose wrench is closest to the demand, by a convex program (Clarabel).

    Parameters: as :class:`~tiltquad.actuation.constrained.ConstrainedAllocation` (whose
    tilt arcs, minimum-speed half-planes, weights and regularization it shares).
    """

    class Config(_Strict):
        """The constrained allocation's program solved exactly (the speed disk as a cone, Clarabel):
        a solver call per sample, on the Python path. Weights of [fx, fy, fz, mx, my, mz] and the
        tilt-rate wedge's horizon (s; default: the servo time constant)."""

        method: Literal["exact"] = "exact"
        weights: tuple[PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal] = (
            1.0, 1.0, 1.0, 10.0, 10.0, 10.0)
        tilt_horizon: Optional[NonNegativeReal] = None

    @classmethod
    def from_config(cls, config, actuation, actuators, sample_time=1e-3):
        return cls(actuation, actuators, config.weights, config.tilt_horizon, sample_time)

    def __init__(self, actuation, actuators, weights=(1.0, 1.0, 1.0, 10.0, 10.0, 10.0), tilt_horizon=None,
                 sample_time=1e-3):
        self.polygon = ConstrainedAllocation(actuation, actuators, weights, tilt_horizon=tilt_horizon,
                                             sample_time=sample_time)
        self.actuation, self.weights = actuation, self.polygon.weights
        self.n = actuation.rotors.count
        p = self.polygon.params
        n2 = 2 * self.n
        A, W2 = actuation.A_c, np.diag(self.weights**2)
        self.P = 2.0 * A.T @ W2 @ A + 2.0 * p[PARAMS.eps] * np.eye(n2)
        self.G = 2.0 * A.T @ W2 + 2.0 * p[PARAMS.eps] * actuation.A_c_pinv
        self.w_lo, self.w_hi, self.a_lo = p[PARAMS.w_lo], p[PARAMS.w_hi], p[PARAMS.a_lo]
        self._pinv = PseudoInverse(actuation)

    def arcs(self, alpha_now, alpha_pinv):
        """Each rotor's ``(lo, hi, full, alpha_p)`` (see :func:`~tiltquad.actuation.constrained.rotor_arc`)."""
        return [rotor_arc(self.polygon.params, float(a), float(b)) for a, b in zip(alpha_now, alpha_pinv)]

    def allocate(self, wrench_B, w_now=None, alpha_now=None):
        """``(w (n,), alpha (n,))`` for the demanded body wrench ``F_Q`` (6,); ``alpha_now`` (n,): the
        delivered tilts (NaN or None: unknown, no rate wedge)."""
        import clarabel
        from scipy import sparse

        n, params = self.n, self.polygon.params
        alpha_now = np.full(n, np.nan) if alpha_now is None else np.asarray(alpha_now, dtype=float)
        wrench_B = np.asarray(wrench_B, dtype=float)
        w, alpha = self._pinv.allocate(wrench_B)
        f_w = np.array([pinv_pair(self._pinv.data, 0, wrench_B, i) for i in range(n)]).ravel()
        arcs = self.arcs(alpha_now, alpha)
        if all(_within(params, f_w[2 * i], f_w[2 * i + 1], *arcs[i]) for i in range(n)):
            return w, alpha
        rows, b, cones = [], [], []
        n2 = 2 * n
        lin = []
        for i, (lo, hi, full, ap) in enumerate(arcs):
            if not full:
                for cs, cc in ((-np.cos(lo), np.sin(lo)), (np.cos(hi), -np.sin(hi))):
                    row = np.zeros(n2)
                    row[2 * i], row[2 * i + 1] = cs, cc
                    lin.append((row, 0.0))
            if self.w_lo > 0:
                row = np.zeros(n2)
                row[2 * i], row[2 * i + 1] = -np.sin(ap), -np.cos(ap)
                lin.append((row, -self.w_lo**2))
        for row, h in lin:
            rows.append(row)
            b.append(h)
        if lin:
            cones.append(clarabel.NonnegativeConeT(len(lin)))
        if np.isfinite(self.w_hi):
            for i in range(n):
                for k in (None, 2 * i, 2 * i + 1):
                    row = np.zeros(n2)
                    if k is not None:
                        row[k] = -1.0
                    rows.append(row)
                    b.append(self.w_hi**2 if k is None else 0.0)
                cones.append(clarabel.SecondOrderConeT(3))
        q = -self.G @ wrench_B
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
        sol = clarabel.DefaultSolver(sparse.csc_matrix(self.P), q, sparse.csc_matrix(np.array(rows)),
                                     np.array(b), cones, settings).solve()
        f_w = np.array(sol.x)
        s, c = f_w[0::2], f_w[1::2]
        # the interior-point solution meets the constraints to the solver's tolerance: put it on them
        lo, hi = np.array([a[0] for a in arcs]), np.array([a[1] for a in arcs])
        w = np.clip(np.sqrt(np.hypot(s, c)), self.w_lo, self.w_hi)
        return w, np.clip(np.arctan2(s, c), lo, hi)
