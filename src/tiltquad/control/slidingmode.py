"""Conventional first-order sliding mode controller (SMC): the chattering the paper argues against."""

import numpy as np

from .base import ControlOutput, Controller, gain_vector


class SlidingModeController(Controller):
    """``F_QM = g^-1 (K1 e2 + ddx1d - f) + g^-1 K sat(S / phi)`` with ``S = K1 e1 + e2``.

    ``sat`` is the sign function when ``boundary_layer`` (phi) is 0, and the
    saturation ``clip(S/phi, -1, 1)`` inside a boundary layer of width phi > 0,
    the usual cure for chattering at the price of a small steady error.

    Parameters
    ----------
    model : tiltquad.dynamics.Dynamics
    k1 : float or array_like (8,)
        Diagonal gain K1 (1/s), > 0.
    k : float or array_like (8,)
        Switching gain K (m/s^2, rad/s^2), > 0; it must exceed the disturbance's bound.
    boundary_layer : float
        phi (m/s, rad/s), >= 0; 0 is the pure sign law.
    """

    def __init__(self, model, k1=8.0, k=5.0, boundary_layer=0.0):
        super().__init__(model)
        self.k1 = gain_vector(k1, "controller.k1")
        self.k = gain_vector(k, "controller.k")
        if not (np.isfinite(boundary_layer) and boundary_layer >= 0):
            raise ValueError(f"controller.boundary_layer: must be finite and >= 0, got {boundary_layer}")
        self.boundary_layer = float(boundary_layer)

    def compute(self, t, xi, dxi, ref):
        e1 = ref.x1d - xi
        e2 = ref.dx1d - dxi
        s = self.k1 * e1 + e2
        switch = np.sign(s) if self.boundary_layer == 0.0 else np.clip(s / self.boundary_layer, -1.0, 1.0)
        M, h = self.model.mass_and_bias(xi, dxi)
        return ControlOutput(M @ (self.k1 * e2 + ref.ddx1d + self.k * switch) + h, s)
