"""Backstepping controller (BC), Eq. (38) with ddx1d where the paper prints dx1d."""

from .base import ControlOutput, Controller, gain_vector


class BacksteppingController(Controller):
    """``F_QM = g^-1 (e1 + K1 e2 + K2 S + ddx1d - f)`` with ``S = K1 e1 + e2``.

    With ``g^-1 = M`` and ``g^-1 f = -(V dxi + G)`` this is
    ``F_QM = M (e1 + K1 e2 + K2 S + ddx1d) + h``.

    Parameters
    ----------
    model : tiltquad.dynamics.Dynamics
    k1, k2 : float or array_like (8,)
        Diagonal gains (1/s), > 0; the paper uses 8 and 2.
    """

    def __init__(self, model, k1=8.0, k2=2.0):
        super().__init__(model)
        self.k1 = gain_vector(k1, "controller.k1")
        self.k2 = gain_vector(k2, "controller.k2")

    def compute(self, t, xi, dxi, ref):
        e1 = ref.x1d - xi
        e2 = ref.dx1d - dxi
        s = self.k1 * e1 + e2
        M, h = self.model.mass_and_bias(xi, dxi)
        f_qm = M @ (e1 + self.k1 * e2 + self.k2 * s + ref.ddx1d) + h
        return ControlOutput(f_qm, s)
