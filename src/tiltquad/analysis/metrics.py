"""Performance measures of a run: settling time, RMS error (Eq. 43), input chattering and effort.

Every function takes arrays (a result's signals) or a finished result, never a simulator object;
:func:`tiltquad.scenarios.measures.measure_run` (a layer up, where a scenario is known) is the one place that turns a
run into its table of measures.
"""

import numpy as np


#: An initial error at most this large (m, rad) starts on its reference: a relative band has no meaning.
ON_REFERENCE = 1e-12


def settling_time(t, error, band=0.02):
    """Settling time of each component of an error signal.

    The band is ``band * |error[0]|`` per component; the settling time is the
    first sample time after the last sample outside the band (0 if the error
    never leaves it, ``inf`` if it is outside at the end). A component that
    starts on its reference (``|error[0]|`` below :data:`ON_REFERENCE`) has no
    band: its settling time is NaN (not applicable), not "never settled".

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    error : ndarray, shape (N, m)
    band : float
        Relative band, > 0 (0.02 for 2 %).

    Returns
    -------
    ndarray, shape (m,)
        Seconds from ``t[0]``.
    """
    t, error = np.asarray(t, dtype=float), np.asarray(error, dtype=float)
    if not (np.isfinite(band) and 0.0 < band < 1.0):  # -1 read "never settled", NaN "settled at once"
        raise ValueError(f"band: must be in (0, 1) (0.02 for 2 %), got {band}")
    if t.ndim != 1 or error.ndim != 2 or error.shape[0] != t.shape[0] or t.shape[0] == 0:
        raise ValueError(f"t (N,) and error (N, m) with N > 0: got shapes {t.shape} and {error.shape}")
    limit = band * np.abs(error[0])
    out = np.empty(error.shape[1])
    for i in range(error.shape[1]):
        on_reference = abs(error[0, i]) <= ON_REFERENCE
        out[i] = np.nan if on_reference else _settled_from(t, np.abs(error[:, i]) > limit[i], t[0])
    return out


def _settled_from(t, outside, t0):
    """Seconds from ``t0`` until the samples flagged ``outside`` (from ``t0`` on) are over for good: 0 if none
    is, ``inf`` if the last sample is (never settled), NaN if the run ends before ``t0`` (not applicable). The
    one rule of :func:`settling_time` and :func:`settling_after`."""
    after = t >= t0 - 1e-12
    if not after.any():
        return np.nan
    last = np.flatnonzero(after & outside)
    if last.size == 0:
        return 0.0
    if last[-1] == len(t) - 1:
        return np.inf
    return float(t[last[-1] + 1] - t0)


def window_mask(t, start, end):
    """Boolean mask of the samples with ``start <= t < end`` (s); the last window of a run includes its end."""
    t = np.asarray(t)
    eps = 1e-9
    mask = (t >= start - eps) & (t < end - eps)
    if end >= t[-1] - eps:
        mask |= np.abs(t - t[-1]) < eps
    return mask


def rms(t, signal, start, end):
    """Root-mean-square of each column of ``signal`` (N, m) over ``start <= t < end`` (Eq. 43), shape (m,).

    ValueError for a window that is not inside the run (``t[0] <= start < end <= t[-1]``, to rounding):
    a window past the end would be the RMS of the part inside it, or of the last sample alone."""
    t, signal = np.asarray(t, dtype=float), np.asarray(signal)
    if not t.size:
        raise ValueError("the run holds no samples")
    if t.ndim != 1 or signal.ndim not in (1, 2) or signal.shape[0] != t.shape[0]:
        raise ValueError(f"t (N,) and signal (N, m): got shapes {t.shape} and {signal.shape}")
    if not np.all(np.isfinite(t)):  # (a NaN time fell out of every window without a word)
        raise ValueError("t: sample times must be finite")
    tol = 1e-9 * max(1.0, abs(float(t[-1])))
    if not (start < end and start >= t[0] - tol and end <= t[-1] + tol):
        raise ValueError(f"window [{start}, {end}) s is not inside this run (t = {t[0]} .. {t[-1]} s)")
    mask = window_mask(t, start, end)
    if not mask.any():
        raise ValueError(f"window [{start}, {end}) s holds no samples of this run (t = {t[0]} .. {t[-1]} s)")
    return np.sqrt(np.mean(signal[mask] ** 2, axis=0))


def total_variation_rate(t, u):
    """Total variation per second of each column of ``u`` (N, m): ``sum |u[k+1] - u[k]| / duration``."""
    duration = t[-1] - t[0]
    return np.sum(np.abs(np.diff(u, axis=0)), axis=0) / duration


def high_frequency_share(t, u, cutoff=50.0, segment=1.0):
    """Share of each column's power above ``cutoff`` Hz, in [0, 1], shape (m,).

    The power spectrum is Welch's estimate: Hann-windowed segments of
    ``segment`` s (half overlapping), each with its linear trend removed, so
    a sustained oscillation (chattering) counts in every segment while a
    single transient counts in one. A constant input has share 0.
    """
    from scipy.signal import welch

    u = np.asarray(u, dtype=float)
    n = u.shape[0]
    fs = (n - 1) / (t[-1] - t[0])
    nperseg = min(n, max(8, int(round(segment * fs))))
    freqs, power = welch(u, fs=fs, nperseg=nperseg, detrend="linear", axis=0)
    total = power[1:].sum(axis=0)
    high = power[freqs > cutoff].sum(axis=0)
    return np.divide(high, total, out=np.zeros_like(high), where=total > 0)


def sample_jitter(u, start_index=0):
    """RMS of the sample-to-sample change ``u[k+1] - u[k]`` of each column from ``start_index`` on, shape (m,).

    NaN where fewer than two samples remain (a run that stopped early).
    """
    u = np.asarray(u)[start_index:]
    if u.shape[0] < 2:
        return np.full(u.shape[1], np.nan)
    return np.sqrt(np.mean(np.diff(u, axis=0) ** 2, axis=0))


def limit_cycle_amplitude(u, start_index=0):
    """Peak-to-peak amplitude of the fast (sample-level) part of each column, shape (m,).

    The slow part is a centred 21-sample moving average; what remains is the
    limit cycle the digital super-twisting law keeps around the sliding surface.
    """
    u = np.asarray(u, dtype=float)[start_index:]
    width = 21
    if u.shape[0] < width + 1:
        return np.full(u.shape[1], np.nan)  # too short (a run that stopped early)
    kernel = np.ones(width) / width
    out = np.empty(u.shape[1])
    for i in range(u.shape[1]):
        slow = np.convolve(u[:, i], kernel, mode="valid")
        fast = u[width // 2: width // 2 + len(slow), i] - slow
        out[i] = fast.max() - fast.min()
    return out


def input_metrics(t, u, steady_from=None):
    """Chattering and effort measures of one input signal ``u`` (N, m).

    Returns
    -------
    dict
        ``peak`` (max |u|), ``range`` (max - min, the scale of its plot),
        ``tv_per_s``, ``hf_share`` (above 50 Hz), ``rms``, and, from
        ``steady_from`` (s) on, ``jitter_rms`` (RMS sample-to-sample change)
        and ``limit_cycle_pp`` (peak-to-peak of the fast part); each a list
        of m floats.
    """
    t = np.asarray(t)
    u = np.asarray(u, dtype=float)
    start = 0 if steady_from is None else int(np.searchsorted(t, steady_from))
    return {
        "peak": np.max(np.abs(u), axis=0).tolist(),
        "range": (np.max(u, axis=0) - np.min(u, axis=0)).tolist(),
        "tv_per_s": total_variation_rate(t, u).tolist(),
        "hf_share": high_frequency_share(t, u).tolist(),
        "rms": np.sqrt(np.mean(u**2, axis=0)).tolist(),
        "jitter_rms": sample_jitter(u, start).tolist(),
        "limit_cycle_pp": limit_cycle_amplitude(u, start).tolist(),
    }


def saturation_time(t, w, alpha, tau, actuators):
    """Seconds each command spent at or beyond its limit: ``{"w": [n], "alpha": [n], "tau": [2]}``.

    ``w, alpha, tau`` are the commanded signals (N, .); ``actuators`` a
    :class:`~tiltquad.model.robot.Actuators`. Each sample counts for one sample period.
    """
    from ..actuation import ActuatorModel

    model = ActuatorModel(actuators, np.asarray(w).shape[1])
    dt = (t[-1] - t[0]) / max(len(t) - 1, 1)
    counts = {"w": np.zeros(model.n), "alpha": np.zeros(model.n), "tau": np.zeros(2)}
    for k in range(len(t)):
        at_w, at_a, at_t = model.saturated(w[k], alpha[k], tau[k])
        counts["w"] += at_w
        counts["alpha"] += at_a
        counts["tau"] += at_t
    return {name: (c * dt).tolist() for name, c in counts.items()}


def shortfall(demand, achieved, threshold=0.01):
    """How far the achieved generalized force fell short of the demand, both (N, 8) (N, N m).

    A sample falls short when the force part (x, y, z; N) or the torque part (the angles and the
    joints; N m) misses its demand by more than ``threshold`` of that part's magnitude.

    Returns
    -------
    dict
        ``fraction`` of such samples, the largest ``force_N`` and ``torque_Nm`` misses (norms).
    """
    demand, achieved = np.asarray(demand, dtype=float), np.asarray(achieved, dtype=float)
    ef = np.linalg.norm(achieved[:, :3] - demand[:, :3], axis=1)
    et = np.linalg.norm(achieved[:, 3:] - demand[:, 3:], axis=1)
    short = (ef > threshold * np.linalg.norm(demand[:, :3], axis=1) + 1e-9) | (
        et > threshold * np.linalg.norm(demand[:, 3:], axis=1) + 1e-9)
    return {"fraction": float(np.mean(short)), "threshold": threshold, "force_N": float(ef.max()),
            "torque_Nm": float(et.max())}


def settling_after(t, error, t0, band):
    """Seconds after ``t0`` (s) until the error's norm (rows of ``error`` (N, m)) is within ``band`` (its unit)
    for good; as :func:`settling_time` answers: ``inf`` if it is outside at the end (never settled), NaN if the
    run ends before ``t0`` (not applicable)."""
    t = np.asarray(t, dtype=float)
    norm = np.linalg.norm(np.asarray(error, dtype=float), axis=1)
    return _settled_from(t, norm > band, t0)


#: Band of the position error (m) within which a run counts as settled after the payload pick-up.
PAYLOAD_BAND_M = 0.02


def held_deviation(e1, coords):
    """How far the coordinates ``coords`` (indices into the paper's order) strayed from a reference that
    holds them: ``(max |e1|, RMS e1)`` per coordinate (m, rad) over the run; ``e1`` (N, 8) = x1d - xi."""
    e = np.asarray(e1, dtype=float)[:, list(coords)]
    return np.max(np.abs(e), axis=0), np.sqrt(np.mean(e ** 2, axis=0))


def tool_error(xi_e, xi_ed):
    """The tool's error in task space, per sample: position ``|p_e - p_ed|`` (m) and orientation,
    the angle of ``R_ed^T R_e`` (rad), from tool coordinates (n, 6) [x, y, z, phi, theta, psi]."""
    from ..core.rotations import euler_matrix

    xi_e, xi_ed = np.asarray(xi_e, dtype=float), np.asarray(xi_ed, dtype=float)
    position = np.linalg.norm(xi_e[:, :3] - xi_ed[:, :3], axis=1)
    # the numpy body of the compiled kernel, on whole columns: one formula for R_WB everywhere
    Re = np.array(euler_matrix.py_func(*xi_e[:, 3:6].T))     # (3, 3, n)
    Rd = np.array(euler_matrix.py_func(*xi_ed[:, 3:6].T))
    cos = (np.einsum("ijn,ijn->n", Rd, Re) - 1.0) / 2.0
    return position, np.arccos(np.clip(cos, -1.0, 1.0))


def tool_error_summary(t, xi_e, xi_ed, start=0.0):
    """Max and RMS of :func:`tool_error` from ``start`` (s) on: ``position_max_m``, ``position_rms_m``,
    ``orientation_max_rad``, ``orientation_rms_rad``, ``from_s``."""
    mask = np.asarray(t) >= start
    pos, ang = tool_error(np.asarray(xi_e)[mask], np.asarray(xi_ed)[mask])
    if not pos.size:
        return None
    return {"from_s": float(start), "position_max_m": float(pos.max()), "position_rms_m": float(np.sqrt(np.mean(pos**2))),
            "orientation_max_rad": float(ang.max()), "orientation_rms_rad": float(np.sqrt(np.mean(ang**2)))}


def contact_samples(result, fn):
    """``(touching, inside)``: boolean arrays (N,) over the samples of a run with contact surfaces, ``fn``
    (N,) the normal force at the samples (N).

    ``touching[k]``: the tool touched at sample ``k`` or at an integrator step since sample ``k - 1`` (the
    ``f_contact_range`` signal's peak is above 0), so that an impact between two samples counts as a touch
    (and, the next sample free, as a loss). ``inside[k]``: the tool touched at samples ``k - 1`` and ``k``
    themselves but the force vanished at a step between them (the range's least is 0): a loss and a new
    contact inside one sample interval. A run logged without the range (a file of an older tiltquad) has
    the samples only.
    """
    at = np.asarray(fn) > 0.0
    inside = np.zeros(len(at), dtype=bool)
    rng = getattr(result, "signals", {}).get("f_contact_range")
    if rng is None:
        return at, inside
    rng = np.asarray(rng)
    inside[1:] = at[:-1] & at[1:] & (rng[1:, 0] <= 0.0)
    return at | (rng[:, 1] > 0.0), inside


def contact_metrics(scenario, result):
    """The force task's measures of a run with contact surfaces, as a JSON-ready dict.

    From the true contact force's normal part ``f_n = f_contact . n`` (N; ``n`` the outward normal of
    the surface the tool pressed on most, ``surface`` its index) and the set-point ``f_d``: ``first_contact_s`` (s; None: never
    touched), and from then on ``peak_force_n`` and ``peak_overshoot`` (``(max f_n - f_d) / f_d``, the
    impact included), ``peak_force_magnitude_n`` (the largest magnitude at any integrator step, so an
    impact between samples is not missed), ``contact_losses`` (times the contact was lost, losses
    inside a sample interval included: :func:`contact_samples`) and ``contact_lost_s`` (s
    without it, at the samples); after the transient (``[force_control] transient`` s after the first contact):
    ``force_rms_error_n`` and ``force_max_error_n`` of ``f_n - f_d`` (N), ``force_mean_n``,
    ``tangential_rms_m`` (the tool's position error against its reference, projected on the
    surface plane, m), and the body's largest tilt ``tilt_max_deg`` (roll, pitch) and yaw deviation
    ``yaw_max_deg`` (deg). ``window_s``: where those were taken.
    """
    from ..core.numbers import unit_vector

    fc = scenario.force_control
    t = result.t
    # the normal of the surface the tool pressed on (the most, over the run), not the force loop's
    # setting: a run without a force loop, or a loop set for another wall, is measured on the wall touched
    normals = np.array([unit_vector(s.normal) for s in scenario.contact.surfaces]).reshape(-1, 3)
    along = result.f_contact @ normals.T if len(normals) else np.zeros((len(t), 1))
    which = int(np.argmax(np.sum(np.maximum(along, 0.0), axis=0))) if len(normals) else 0
    n = normals[which] if len(normals) else fc.unit_normal
    fn = along[:, which]
    out = {"setpoint_n": fc.setpoint, "normal": n.tolist(), "surface": which, "first_contact_s": None}
    touching, inside = contact_samples(result, fn)
    if not np.any(touching):
        return out
    i0 = int(np.argmax(touching))
    after = touching[i0:]
    lost = np.flatnonzero(after[:-1] & ~after[1:])
    inside = inside[i0:]
    out.update(first_contact_s=float(t[i0]), peak_force_n=float(np.max(fn[i0:])),
               peak_overshoot=float((np.max(fn[i0:]) - fc.setpoint) / fc.setpoint),
               contact_losses=int(lost.size + np.count_nonzero(inside)),
               contact_lost_s=float(np.sum(~after[1:]) * scenario.sample_time))
    if "f_contact_range" in getattr(result, "signals", {}):
        out["peak_force_magnitude_n"] = float(np.max(result.signals["f_contact_range"][i0:, 1]))
    start = t[i0] + fc.transient
    m = t >= start
    if not np.any(m):
        return out
    from ..control.force import setpoint_series

    err = fn[m] - setpoint_series(fc, t, getattr(result, "f_contact_meas", result.f_contact), scenario.sensing.noise_force)[m]
    pos = (result.xi_e - result.xi_ed)[m, :3]
    tangential = pos - np.outer(pos @ n, n)
    out.update(window_s=[float(start), float(t[-1])], force_rms_error_n=float(np.sqrt(np.mean(err ** 2))),
               force_max_error_n=float(np.max(np.abs(err))), force_mean_n=float(np.mean(fn[m])),
               tangential_rms_m=float(np.sqrt(np.mean(np.sum(tangential ** 2, axis=1)))),
               tilt_max_deg=float(np.degrees(np.max(np.abs(result.xi[m, 3:5])))),
               yaw_max_deg=float(np.degrees(np.max(np.abs(result.xi[m, 5] - result.x1d[m, 5])))))
    return out


#: The steady window of a run's inputs (limit cycle, jitter): its last this many seconds (s) ...
STEADY_WINDOW_S = 10.0
#: ... from no earlier than this long (s) after the last switch of what acts on the plant.
SETTLE_AFTER_SWITCH_S = 1.0


def wind_on(wind):
    """``[t_on, t_off]`` (s; ``t_off`` None: to the end) of a wind section, ``[0, None]`` for a wind on
    all along (Dryden, CSV), None for no wind: the one reading of a wind's switch times."""
    if wind.kind == "none":
        return None
    t_on, t_off = getattr(wind, "t_on", None), getattr(wind, "t_off", None)
    return [0.0 if t_on is None else float(t_on), None if t_off is None else float(t_off)]


def steady_start(scenario):
    """Start (s) of the window over which a run's inputs are measured as steady (:func:`measure_run`'s
    ``inputs`` and ``limit_cycle``): the last :data:`STEADY_WINDOW_S` of the run, beginning no earlier
    than :data:`SETTLE_AFTER_SWITCH_S` after the last switch inside the run of what acts on the plant
    (the wind's ``t_on`` or ``t_off``, the payload's pick-up). A window that starts at a switch
    measures the step's transient, not the limit cycle. At or past the end when a switch is in the
    run's last second: the measures are then NaN."""
    switches = list(wind_on(scenario.wind) or ())
    if scenario.payload is not None:
        switches.append(scenario.payload.t_attach)
    inside = [float(t) for t in switches if t is not None and 0.0 < float(t) < scenario.duration]
    start = max(0.0, scenario.duration - STEADY_WINDOW_S)
    return max([start] + [t + SETTLE_AFTER_SWITCH_S for t in inside])
