"""Backstepping-based super-twisting sliding mode controller (BSTSMC), Eqs. (21)-(26)."""

import numpy as np

from .base import ControlOutput, Controller, gain_vector


class SuperTwistingController(Controller):
    """``F_QM = g^-1 (K1 e2 + ddx1d - f) + g^-1 (rho1 S/||S||^(1/2) + rho2 z)``.

    ``S = K1 e1 + e2``; ``z`` is the super-twisting integral of ``S/||S||``, a
    controller state updated at the samples: ``z_{k+1} = z_k + T_s S_k/||S_k||``
    (``z_0 = 0``; ``S/||S||`` and ``S/||S||^(1/2)`` are 0 at ``S = 0``).

    Parameters
    ----------
    model : tiltquad.dynamics.Dynamics
    k1 : float or array_like (8,)
        Diagonal gain K1 (1/s), > 0; the paper uses 8.
    rho1, rho2 : float
        Super-twisting gains, > 0; the paper uses 14.5 and 100.
    """

    def __init__(self, model, k1=8.0, rho1=14.5, rho2=100.0):
        super().__init__(model)
        self.k1 = gain_vector(k1, "controller.k1")
        for name, value in (("rho1", rho1), ("rho2", rho2)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"controller.{name}: must be finite and > 0, got {value}")
        self.rho1 = float(rho1)
        self.rho2 = float(rho2)
        self.z = np.zeros(8)

    def gain_conditions(self, disturbance_bound):
        """Which of the paper's sufficient conditions the gains meet for ``||Xi|| < d``.

        Eq. (27): ``rho1 > sqrt(2 rho2)`` and ``rho2 > 4 d``; Eq. (33), the relaxed one:
        ``rho1 > sqrt(2 rho2)`` and ``rho2 > d``. The paper's gains (14.5, 100) with its
        estimate d = 80 meet (33) only.

        Returns
        -------
        dict
            ``{"eq27": bool, "eq33": bool, "rho1_min": sqrt(2 rho2), "d": d}``.
        """
        d = float(disturbance_bound)
        if not (np.isfinite(d) and d >= 0):
            raise ValueError(f"disturbance_bound: must be finite and >= 0, got {disturbance_bound}")
        rho1_ok = self.rho1 > np.sqrt(2.0 * self.rho2)
        return {"eq27": bool(rho1_ok and self.rho2 > 4.0 * d), "eq33": bool(rho1_ok and self.rho2 > d),
                "rho1_min": float(np.sqrt(2.0 * self.rho2)), "d": d}

    def reset(self, sample_time):
        super().reset(sample_time)
        self.z = np.zeros(8)

    def compute(self, t, xi, dxi, ref):
        e1 = ref.x1d - xi
        e2 = ref.dx1d - dxi
        s = self.k1 * e1 + e2
        norm = np.sqrt(s @ s)
        if norm > 0.0:
            unit, root = s / norm, s / np.sqrt(norm)
        else:
            unit = root = np.zeros(8)
        M, h = self.model.mass_and_bias(xi, dxi)
        f_qm = M @ (self.k1 * e2 + ref.ddx1d + self.rho1 * root + self.rho2 * self.z) + h
        self.z = self.z + self.sample_time * unit
        return ControlOutput(f_qm, s)
