"""Wind forces in the compiled loop (Numba): the built-in wind models as one packed tuple.

:func:`pack_wind` turns a :mod:`tiltquad.wind` model (after its ``reset``) into plain
arrays; :func:`wind_force` evaluates them at a time and state exactly as the model's
``force`` does, so both paths of the simulator see the same wind.
"""

import numpy as np
from numba import njit

#: Kind codes of the packed tuple.
NONE, SINUSOID, CONSTANT, GUST, TABULATED, DRYDEN = range(6)


@njit(cache=True, error_model="numpy", inline="always")
def wind_force(wind, t, dxi, out):
    """Wind force (3,) N in F_W at time ``t`` with the translational rates ``dxi[0:3]``, into ``out``.

    ``wind = (kind, vec (3,), f (4,), tab_t (N,), tab_v (N, 3), gust (3, M), axes (3, 3))``, see :func:`pack_wind`.
    """
    kind, vec, f, tab_t, tab_v, gust, axes = wind
    for i in range(3):
        out[i] = 0.0
    if kind == SINUSOID:  # vec amplitude, f = (omega, t_on, t_off)
        if f[1] <= t < f[2]:
            s = np.sin(f[0] * t) + np.cos(f[0] * t)
            for i in range(3):
                out[i] = vec[i] * s
    elif kind == CONSTANT:  # vec force, f = (t_on, t_off)
        if f[0] <= t < f[1]:
            for i in range(3):
                out[i] = vec[i]
    elif kind == GUST:  # 1-cosine: vec amplitude, f = (start, length)
        if f[0] <= t < f[0] + f[1]:
            c = 1.0 - np.cos(2.0 * np.pi * (t - f[0]) / f[1])
            for i in range(3):
                out[i] = (0.5 * vec[i]) * c
    elif kind == TABULATED:  # linear between samples (np.interp), zero outside
        n = tab_t.shape[0]
        if tab_t[0] <= t <= tab_t[n - 1]:
            if t == tab_t[n - 1]:
                for i in range(3):
                    out[i] = tab_v[n - 1, i]
            else:
                j = np.searchsorted(tab_t, t, side="right") - 1
                for i in range(3):
                    slope = (tab_v[j + 1, i] - tab_v[j, i]) / (tab_t[j + 1] - tab_t[j])
                    out[i] = slope * (t - tab_t[j]) + tab_v[j, i]
    elif kind == DRYDEN:  # drag: vec mean wind, f = (0.5 rho CdA, dt), gust (3, M) samples per component
        pos = max(t, 0.0) / f[1]
        j = int(pos)
        frac = pos - j
        v0, v1, v2 = 0.0, 0.0, 0.0
        for c in range(3):
            g = (1.0 - frac) * gust[c, j] + frac * gust[c, j + 1]
            v0 += g * axes[c, 0]
            v1 += g * axes[c, 1]
            v2 += g * axes[c, 2]
        v0, v1, v2 = vec[0] + v0 - dxi[0], vec[1] + v1 - dxi[1], vec[2] + v2 - dxi[2]
        s = f[0] * np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        out[0], out[1], out[2] = s * v0, s * v1, s * v2


def pack_wind(wind, duration):
    """The tuple :func:`_wind` takes for a built-in wind model (after its ``reset``).

    Dryden turbulence is sampled ahead to ``duration``, in the order the Python path would
    draw it (one block of each component per 4096 samples, in time order).
    """
    from ..wind import ConstantWind, DrydenWind, OneMinusCosineGust, SinusoidalWind, TabulatedWind

    z3, z4, zt, zv, zg, za = np.zeros(3), np.zeros(4), np.zeros(2), np.zeros((2, 3)), np.zeros((3, 2)), np.eye(3)
    f = z4.copy()
    if type(wind) is SinusoidalWind:
        f[:3] = wind.angular_frequency, wind.t_on, wind.t_off
        return SINUSOID, np.asarray(wind.amplitude, float), f, zt, zv, zg, za
    if type(wind) is ConstantWind:
        f[:2] = wind.t_on, wind.t_off
        return CONSTANT, np.asarray(wind.value, float), f, zt, zv, zg, za
    if type(wind) is OneMinusCosineGust:
        f[:2] = wind.start, wind.length
        return GUST, np.asarray(wind.amplitude, float), f, zt, zv, zg, za
    if type(wind) is TabulatedWind:
        return TABULATED, z3, f, np.ascontiguousarray(wind.t, float), np.ascontiguousarray(wind.values, float), zg, za
    if type(wind) is DrydenWind:
        block = 4096 * wind.dt
        t = 0.0
        while True:  # what the Python path's calls in time order would have drawn, block by block
            wind.gust(t)
            if t > duration:
                break
            t = min(t + block, duration + 2.0 * wind.dt)
        gust = np.array([c.values for c in wind.components])
        f[:2] = 0.5 * wind.air_density * wind.drag_area, wind.dt
        return DRYDEN, np.asarray(wind.mean, float), f, zt, zv, np.ascontiguousarray(gust), np.ascontiguousarray(wind.axes)
    return NONE, z3, f, zt, zv, zg, za


def compiled_wind(wind):
    """Whether the compiled loop has this wind model (the exact built-in classes only)."""
    from ..wind import ConstantWind, DrydenWind, NoWind, OneMinusCosineGust, SinusoidalWind, TabulatedWind

    return type(wind) in (NoWind, SinusoidalWind, ConstantWind, OneMinusCosineGust, TabulatedWind, DrydenWind)
