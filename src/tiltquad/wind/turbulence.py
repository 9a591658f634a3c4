"""Dryden turbulence (MIL-F-8785C, low altitude): gust velocities from shaping filters.

Form (MIL-F-8785C, also MATLAB's "Dryden Wind Turbulence Model (Continuous)"), with
V the speed that convects the frozen turbulence past the vehicle (Taylor's hypothesis):

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2
    H_w(s) = sigma_w sqrt(L_w / (pi V)) (1 + sqrt(3) (L_w / V) s) / (1 + (L_w / V) s)^2

Low altitude (h in ft, 10 <= h <= 1000): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, W20 the wind speed
at 20 ft: 15 (light), 30 (moderate), 45 (severe) knots.

Hover: with airspeed V -> 0 the time constants L/V grow without bound, so V is the mean
wind speed, floored at ``min_speed`` (1 m/s by default): a hovering vehicle sees the
turbulence the mean wind carries past it. Each axis is sampled exactly (the filter's state
transition and the covariance of the integrated white noise, Van Loan's method) on a grid of
``dt`` and interpolated linearly, so the variance is exactly sigma^2 at any ``dt``.
"""

import numpy as np

FT = 0.3048
#: Samples drawn at a time when a component is extended.
BLOCK = 4096
KNOT = 0.514444
W20 = {"light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}


def low_altitude_parameters(altitude, intensity):
    """``(sigma (3,) m/s, L (3,) m)`` for u, v, w at ``altitude`` (m) and ``intensity`` ('light'|'moderate'|'severe')."""
    if intensity not in W20:
        raise ValueError(f"intensity: must be one of {sorted(W20)}, got {intensity!r}")
    h = min(max(altitude / FT, 10.0), 1000.0)
    f = 0.177 + 0.000823 * h
    L_w = h
    L_uv = h / f**1.2
    sigma_w = 0.1 * W20[intensity]
    sigma_uv = sigma_w / f**0.4
    return np.array([sigma_uv, sigma_uv, sigma_w]), np.array([L_uv, L_uv, L_w]) * FT


def _filter(order, tau):
    """Unit-gain state space (A, B, C) of 1/(1 + tau s) or (1 + sqrt(3) tau s)/(1 + tau s)^2."""
    if order == 1:
        return np.array([[-1.0 / tau]]), np.array([1.0 / tau]), np.array([1.0])
    a = 1.0 / tau
    A = np.array([[0.0, 1.0], [-a * a, -2.0 * a]])
    B = np.array([0.0, 1.0])
    C = np.array([a * a, np.sqrt(3.0) * tau * a * a])
    return A, B, C


def psd(omega, sigma, length, speed, order):
    """One-sided PSD (m^2/s^2 per rad/s) of the Dryden component at angular frequencies ``omega`` (rad/s)."""
    tau = length / speed
    x = (tau * omega) ** 2
    if order == 1:
        return sigma**2 * (2 * tau / np.pi) / (1 + x)
    return sigma**2 * (tau / np.pi) * (1 + 3 * x) / (1 + x) ** 2


class DrydenComponent:
    """One axis of Dryden turbulence, sampled exactly every ``dt`` s, extended on demand."""

    def __init__(self, sigma, length, speed, order, dt, rng):
        from scipy.linalg import expm, solve_continuous_lyapunov

        A, B, C = _filter(order, length / speed)
        n = A.shape[0]
        P = solve_continuous_lyapunov(A, -np.outer(B, B))  # stationary covariance for unit intensity
        self.scale = sigma / np.sqrt(C @ P @ C)
        # Van Loan: Phi = e^(A dt), Q = int_0^dt e^(A s) B B^T e^(A^T s) ds
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = -A
        M[:n, n:] = np.outer(B, B)
        M[n:, n:] = A.T
        E = expm(M * dt)
        self.Phi = E[n:, n:].T
        Q = self.Phi @ E[:n, n:]
        self.Lq = np.linalg.cholesky(0.5 * (Q + Q.T) + 1e-300 * np.eye(n))
        self.C, self.dt, self.rng = C, float(dt), rng
        self.state = np.linalg.cholesky(P) @ rng.standard_normal(n)
        self.values = np.array([self.scale * (C @ self.state)])

    def _extend(self, n):
        out = np.empty(n)
        noise = self.rng.standard_normal((n, self.state.size))
        x = self.state
        for k in range(n):
            x = self.Phi @ x + self.Lq @ noise[k]
            out[k] = self.scale * (self.C @ x)
        self.state = x
        self.values = np.concatenate([self.values, out])

    def at(self, t):
        """Gust velocity (m/s) at time ``t`` >= 0 (s), linear between grid samples."""
        pos = t / self.dt
        k = int(pos)
        while k + 1 >= len(self.values):
            self._extend(BLOCK)
        frac = pos - k
        return (1.0 - frac) * self.values[k] + frac * self.values[k + 1]
