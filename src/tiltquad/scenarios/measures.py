"""A run's table of measures: the one place that turns a scenario's run into them (the study, the batch API
and the campaigns all call :func:`measure_run`). It sits above :mod:`tiltquad.analysis.metrics`, whose functions take
arrays, because it reads the scenario (its windows, payload, contact and actuators)."""

import numpy as np

from ..config import Scenario
from ..analysis.metrics import (PAYLOAD_BAND_M, contact_metrics, input_metrics, rms, saturation_time, settling_after, settling_time,
                      shortfall, steady_start, tool_error_summary)


def _finite_or_none(values, labels):
    return {c: (float(v) if np.isfinite(v) else None) for c, v in zip(labels, values)}


def measure_run(scenario, result, full=False):
    """The measures of one run, as a JSON-ready dict: the one builder the study, the batch API and
    the campaigns use.

    Always: ``status``, ``message``, ``samples``; for a run of two samples or more,
    ``settling_time_s`` per coordinate (s; None where not settled at the end, or where it has no meaning:
    ``settling_na`` lists the coordinates that start on their reference), ``final_error``
    per coordinate (m, rad), ``peak`` of each commanded input (``w`` rad/s, ``alpha`` rad,
    ``tau`` N m; lists), ``shortfall`` (:func:`shortfall` of the achieved force), ``tool_error``
    (:func:`tool_error_summary` from the first RMS window's start, or over the whole run: the
    tool's position and orientation error in task space), and, for a completed run, ``rms_e1`` over each of the scenario's RMS windows (lists of 8). ``full`` adds ``inputs`` (:func:`input_metrics` of w, alpha, tau; their steady
    measures from :func:`steady_start` on), ``saturated_s`` (:func:`saturation_time`), ``limits`` (the plant's actuators),
    ``settling_after_payload_s`` (:func:`settling_after` the pick-up, in :data:`PAYLOAD_BAND_M` of
    position error) and ``limit_cycle`` (the rotor-speed jitter and peak-to-peak limit cycle over hover speed).
    A run with contact surfaces also gets ``contact`` (:func:`contact_metrics`).

    Parameters
    ----------
    scenario : tiltquad.config.Scenario
    result : tiltquad.sim.SimResult
    """
    import dataclasses

    from ..sim.result import COORDS, SimResult

    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: need a tiltquad.config.Scenario, got {type(scenario).__name__}")
    if not isinstance(result, SimResult):
        raise TypeError(f"result: need a tiltquad.sim.SimResult, got {type(result).__name__}")
    out = {"status": str(result.status), "message": result.message, "samples": int(result.samples)}
    if result.samples < 2:
        return out
    t = result.t
    settle = settling_time(t, result.e1)
    out["settling_time_s"] = _finite_or_none(settle, COORDS)
    # None above is both "never settled" and "n/a": the coordinates that start on their reference say which
    out["settling_na"] = [c for c, v in zip(COORDS, settle) if np.isnan(v)]
    out["final_error"] = {c: float(v) for c, v in zip(COORDS, result.e1[-1])}
    out["peak"] = {name: np.max(np.abs(getattr(result, name)), axis=0).tolist() for name in ("w", "alpha", "tau")}
    if "f_qm_achieved" in result.signals:
        out["shortfall"] = shortfall(result.f_qm, result.f_qm_achieved)
    if result.ok and scenario.rms_windows:
        out["rms_e1"] = {f"{a:g}-{b:g}": rms(t, result.e1, a, b).tolist() for a, b in scenario.rms_windows}
    if np.all(np.isfinite(result.xi_e)) and np.all(np.isfinite(result.xi_ed)):
        # from the first RMS window on (the tracking runs start away from the reference), else the whole run
        start = min((a for a, _ in scenario.rms_windows), default=0.0)
        out["tool_error"] = tool_error_summary(t, result.xi_e, result.xi_ed, start)
    if scenario.contact.surfaces and "f_contact" in result.signals:
        out["contact"] = contact_metrics(scenario, result)
    if not full:
        return out
    steady = steady_start(scenario)
    out["inputs"] = {name: input_metrics(t, getattr(result, name), steady_from=steady) for name in ("w", "alpha", "tau")}
    actuators = scenario.plant_robot.actuators
    out["limits"] = dataclasses.asdict(actuators)
    out["saturated_s"] = saturation_time(t, result.w, result.alpha, result.tau, actuators)
    if scenario.payload is not None and scenario.payload.t_attach < t[-1]:
        after = settling_after(t, result.e1[:, :3], scenario.payload.t_attach, PAYLOAD_BAND_M)
        out["settling_after_payload_s"] = float(after) if np.isfinite(after) else None  # never settled: None
        out["payload_band_m"] = PAYLOAD_BAND_M
    hover = scenario.robot.hover_rotor_speed
    out["limit_cycle"] = {
        "from_s": steady,
        "w_jitter_rms_over_hover": (np.array(out["inputs"]["w"]["jitter_rms"]) / hover).tolist(),
        "w_pp_over_hover": (np.array(out["inputs"]["w"]["limit_cycle_pp"]) / hover).tolist(),
        "hover_rotor_speed": hover,
    }
    return out
