"""The task kinds of contact: push on a wall, slide along it, write a path on it with a drawn force profile."""

from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, field_validator

from ...core.numbers import NonNegativeReal, PositiveReal
from ..judging import JudgeConfig, Judgement, Outcome, _stop_time
from .base import TASKS, Range


# --- push and slide: contact ----------------------------------------------------------------------

class _Contact:
    """Shared draws and judge of the contact tasks: a wall of random stiffness and friction, a random
    normal force set-point."""

    @staticmethod
    def draw(config, rng):
        return {"stiffness_n_m": config.stiffness.draw(rng), "friction": config.friction.draw(rng),
                "setpoint_n": config.setpoint.draw(rng)}

    @staticmethod
    def apply(config, data, draws):
        from ...config import contact_substeps_needed

        surfaces = data["contact"]["surfaces"]
        for s in surfaces:
            s.update(stiffness=draws["stiffness_n_m"], friction=draws["friction"])
        fc = dict(data.get("force_control") or {})
        # the task's set-point is constant (a controller file's own profile is not the task's; write sets one)
        fc.update(setpoint=draws["setpoint_n"], normal=list(surfaces[0]["normal"]), transient=config.transient_s,
                  profile_amplitude=0.0)
        data["force_control"] = fc
        # the plant step the drawn wall needs (the scenario's own check, docs/contact.md); where no
        # count does, the scenario's check refuses the run naming the wall
        need = contact_substeps_needed(data)
        integrator = dict(data.get("integrator") or {})
        if need is not None and need > integrator.get("substeps", 1):
            integrator["substeps"] = need
            data["integrator"] = integrator

    @staticmethod
    def _setpoint(scenario, result, draws):
        """The normal force the run was asked for at each sample (N,) N: the drawn set-point (push, slide)."""
        return np.full(len(result.t), draws["setpoint_n"])

    @classmethod
    def _force(cls, config, scenario, result, draws):
        """Force measures from the first contact on, along the wall's normal (the surfaces touched)."""
        from ...analysis.metrics import contact_samples

        t = result.t
        n = np.asarray(scenario.contact.surfaces[0].normal, dtype=float)
        n = n / np.max(np.abs(n))
        n = n / np.linalg.norm(n)
        fn = result.f_contact @ n  # the wall pushes the tool along its outward normal: f . n >= 0
        touching, inside = contact_samples(result, fn)  # an impact or a loss between samples included
        m = {"stopped_at_s": _stop_time(result), "first_contact_s": None}
        if not touching.any():
            return m, None, None
        i0 = int(np.argmax(touching))
        start = t[i0] + config.transient_s
        w = t >= start
        m["first_contact_s"] = float(t[i0])
        m["peak_force_n"] = float(fn[i0:].max())
        if config.approach_max_m_s is not None:
            m["approach_speed_m_s"] = _approach_speed(result, n, i0)
        if not w.any():
            return m, None, w
        on = touching[w]
        err = fn[w] - cls._setpoint(scenario, result, draws)[w]
        inside = inside[w][1:]  # lost and regained inside a sample interval
        m.update(window_start_s=float(start), force_rms_error_n=float(np.sqrt(np.mean(err ** 2))),
                 force_max_error_n=float(np.max(np.abs(err))), force_mean_n=float(np.mean(fn[w])),
                 contact_losses=int(np.count_nonzero(on[:-1] & ~on[1:]) + (0 if on[0] else 1)
                                    + np.count_nonzero(inside)),
                 relative_rms_error=float(np.sqrt(np.mean(err ** 2)) / draws["setpoint_n"]))
        pos = (result.xi_e - result.xi_ed)[w, :3]
        tangential = pos - np.outer(pos @ n, n)
        m["tangential_rms_m"] = float(np.sqrt(np.mean(np.sum(tangential ** 2, axis=1))))
        return m, m["force_rms_error_n"], w

    @classmethod
    def judge(cls, config, scenario, result, draws):
        m, score, _ = cls._force(config, scenario, result, draws)
        if not result.ok:
            return Judgement(Outcome.STOPPED, None, m, [f"{result.status}: {result.message}"])
        checks = cls._checks(config, m, draws) + cls._more_checks(config, m)
        reasons = [why for ok, why in checks if not ok]
        return Judgement(Outcome.FAIL if reasons else Outcome.PASS, score, m, reasons)

    @staticmethod
    def _more_checks(config, m):
        """The task's own checks beyond the force's (none for the push)."""
        return []

    @classmethod
    def _checks(cls, config, m, draws):
        if m.get("first_contact_s") is None:
            return [(False, "the tool never touched the wall")]
        if "force_rms_error_n" not in m:
            return [(False, f"no samples {config.transient_s:g} s after the first contact")]
        return [(m["relative_rms_error"] <= config.rms_max_fraction,
                 f"force RMS error {m['force_rms_error_n']:.3g} N is {100 * m['relative_rms_error']:.3g} % of the "
                 f"{draws['setpoint_n']:.3g} N set-point (> {100 * config.rms_max_fraction:g} %)"),
                (m["contact_losses"] <= config.losses_max,
                 f"{m['contact_losses']} contact losses after the transient (> {config.losses_max})")] + (
            [] if config.impact_max_n is None else
            [(m["peak_force_n"] <= config.impact_max_n,
              f"the normal force peaked at {m['peak_force_n']:.3g} N (> {config.impact_max_n:g} N)")]) + (
            [] if config.approach_max_m_s is None else
            [(m["approach_speed_m_s"] <= config.approach_max_m_s,
              f"the tool met the wall at {m['approach_speed_m_s']:.3g} m/s (> {config.approach_max_m_s:g} m/s)")])


def _approach_speed(result, n, i0):
    """The tool's speed into the wall (m/s, along ``-n``, the unit outward normal) over the sample interval
    that ends at the first contact ``i0`` (0 where the run starts touching)."""
    if i0 == 0:
        return 0.0
    p = result.xi_e[i0 - 1:i0 + 1, :3]
    return float(max(0.0, -(p[1] - p[0]) @ n / (result.t[i0] - result.t[i0 - 1])))


class _ContactConfig(JudgeConfig):
    stiffness: Range = Range(low=2e3, high=2e4)         # N/m
    friction: Range = Range(low=0.1, high=0.5)          # Coulomb coefficient, 1
    setpoint: Range = Range(low=2.0, high=8.0)          # N
    transient_s: NonNegativeReal = 1.0                  # s after the first contact left out
    rms_max_fraction: PositiveReal = 0.10               # of the set-point
    losses_max: Annotated[int, Field(ge=0)] = 0
    #: N: the largest normal force from the first contact on (None: not judged, as in v1); what a
    #: probe, a tool tip or the wall tolerates, and what an approach too fast shows first.
    impact_max_n: Optional[PositiveReal] = None
    #: m/s: the tool's largest speed into the wall at the first contact (None: not judged, as in v1)
    approach_max_m_s: Optional[PositiveReal] = None


@TASKS.add
class Push(_Contact):
    """Approach a wall of random stiffness and friction and hold a random normal force on it.

    Score: RMS of the normal force's error (N) from ``transient_s`` after the first contact on.
    Pass: completed, touched, that RMS at most ``rms_max_fraction`` of the set-point, and at most
    ``losses_max`` contact losses in that window.
    """

    class Config(_ContactConfig):
        kind: Literal["push"] = "push"
        description: str = ""


@TASKS.add
class Slide(_Contact):
    """The push, then a slide of the tool along the wall (the base scenario's waypoints).

    Score: RMS of the normal force's error (N) after the transient. Pass: as the push, and the
    tool's RMS position error along the wall's plane at most ``tangential_max_m``.
    """

    class Config(_ContactConfig):
        kind: Literal["slide"] = "slide"
        description: str = ""
        tangential_max_m: PositiveReal = 0.02          # m

    @staticmethod
    def _more_checks(config, m):
        if "tangential_rms_m" not in m:
            return []
        return [(m["tangential_rms_m"] <= config.tangential_max_m,
                 f"tangential RMS error {m['tangential_rms_m']:.3g} m (> {config.tangential_max_m:g} m)")]


@TASKS.add
class Write(Slide):
    """Write on the wall: the slide's path along it while the normal force follows a drawn profile, a swing of
    ``amplitude_fraction`` of the set-point with period ``period`` from ``transient_s`` after the first contact
    (the literature's hardest interaction figure: Guo et al., "Flying Calligrapher", 2024, flew 0.7 N force
    RMSE and 2.9 cm tool RMSE while writing with a varying force).

    Score: RMS of the normal force's error against the profile (N) from ``transient_s`` after the first
    contact. Pass: as the slide (the RMS at most ``rms_max_fraction`` of the mean set-point, no loss, the
    tool's RMS error along the wall at most ``tangential_max_m``), and that RMS at most ``rms_max_n``.
    """

    class Config(Slide.Config):
        kind: Literal["write"] = "write"
        amplitude_fraction: Range = Range(low=0.2, high=0.5)   # of the drawn set-point
        period: Range = Range(low=1.5, high=4.0)        # s
        rms_max_n: PositiveReal = 0.7                   # N

        @field_validator("amplitude_fraction")
        @classmethod
        def _presses(cls, v):
            if not (0.0 <= v.low and v.high < 1.0):
                raise ValueError(f"the swing is a fraction of the set-point in [0, 1) (the tool keeps pressing), "
                                 f"got {v.low:g}-{v.high:g}")
            return v

        @field_validator("period")
        @classmethod
        def _period(cls, v):
            if not v.low > 0.0:
                raise ValueError(f"a period is positive, got {v.low:g} s at the low end")
            return v

    @classmethod
    def draw(cls, config, rng):
        return {**_Contact.draw(config, rng), "amplitude_fraction": config.amplitude_fraction.draw(rng),
                "period_s": config.period.draw(rng)}

    @staticmethod
    def apply(config, data, draws):
        _Contact.apply(config, data, draws)
        data["force_control"].update(profile_amplitude=draws["amplitude_fraction"] * draws["setpoint_n"],
                                     profile_period=draws["period_s"], profile_start=config.transient_s)

    @staticmethod
    def _setpoint(scenario, result, draws):
        from ...control.force import setpoint_series

        return setpoint_series(scenario.force_control, result.t, result.f_contact_meas, scenario.sensing.noise_force)

    @staticmethod
    def _more_checks(config, m):
        if "force_rms_error_n" not in m:
            return []
        return Slide._more_checks(config, m) + [
            (m["force_rms_error_n"] <= config.rms_max_n,
             f"force RMS error {m['force_rms_error_n']:.3g} N against the profile (> {config.rms_max_n:g} N)")]
