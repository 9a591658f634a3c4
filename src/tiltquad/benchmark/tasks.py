"""The benchmark's task kinds: what each draws at random, and how a finished run is judged.

A task kind is a class with a ``Config`` (its pydantic model: ``kind``, the ranges it draws
from, the thresholds of its success criterion; units in every field), ``draw(config, rng)``
(the run's random values, a dict of numbers), ``apply(config, data, draws)`` (writes them into
the scenario mapping) and ``judge(config, scenario, result, draws)`` (a
:class:`~tiltquad.benchmark.judging.Judgement`); :func:`judge_run` adds what every task may judge
(:mod:`tiltquad.benchmark.judging`).
The suite file (``v1.toml``) holds each task's base scenario and its ``Config`` values;
``docs/benchmark.md`` gives the reason for every threshold.

Every judge reads a finished run's signals only (arrays in SI units), never the simulator.
"""

import math
from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, field_validator

from ..campaign.spec import Bounds
from ..numbers import NonNegativeReal, PositiveReal
from ..registry import Registry
from .judging import (JudgeConfig, Judgement, Outcome, _stop_time, _tilt_deviation_deg, _verdict,
                      arm_measures, censored, divergence, censored_settling)


class Range(Bounds):
    """A value drawn uniformly from ``[low, high]`` (the field's units)."""


TASKS = Registry("task")


def judge_run(config, scenario, result, draws):
    """The :class:`Judgement` of a finished run: its task kind's judge, then what :class:`JudgeConfig`
    asks for (the arm's bounds, divergence, the censored score); v1's tasks ask for none of it. A run
    stopped at its first sample is ``stopped`` here: it has nothing a kind's measures can reduce."""
    if not result.ok and result.samples < 2:
        return censored(config, Judgement(Outcome.STOPPED, None, {"stopped_at_s": _stop_time(result)},
                                          [f"{result.status}: {result.message}"]))
    judged = TASKS[config.kind].judge(config, scenario, result, draws)
    if judged.outcome in (Outcome.PASS, Outcome.FAIL):
        m, checks = arm_measures(config, result)
        judged.measures.update(m)
        judged.reasons += [why for ok, why in checks if not ok]
        if judged.reasons and judged.outcome is Outcome.PASS:
            judged.outcome = Outcome.FAIL
    why = divergence(config, result)
    if why is not None:
        judged.outcome, judged.score = Outcome.DIVERGED, None
        judged.reasons = [why] + judged.reasons
    return censored(config, judged)


# --- hover ----------------------------------------------------------------------------------------

@TASKS.add
class Hover:
    """Hold a pose in Dryden turbulence with a discrete 1-cosine gust of random size, direction and timing.

    Score: RMS of the position error (m) from ``settle_s`` on. Pass: completed, largest position
    error at most ``position_max_m`` and largest roll or pitch deviation at most ``tilt_max_deg``.
    """

    class Config(JudgeConfig):
        kind: Literal["hover"] = "hover"
        description: str = ""
        gust_speed: Range = Range(low=3.0, high=8.0)       # m/s, peak horizontal air speed of the gust
        gust_start: Range = Range(low=2.0, high=5.0)       # s
        gust_length: Range = Range(low=0.5, high=2.0)      # s
        settle_s: NonNegativeReal = 1.0                    # s: the score's window starts here
        position_max_m: PositiveReal = 0.10                # m
        tilt_max_deg: PositiveReal = 10.0                  # deg

    @staticmethod
    def draw(config, rng):
        return {"gust_speed_m_s": config.gust_speed.draw(rng), "gust_azimuth_rad": float(rng.uniform(0.0, 2.0 * math.pi)),
                "gust_start_s": config.gust_start.draw(rng), "gust_length_s": config.gust_length.draw(rng)}

    @staticmethod
    def apply(config, data, draws):
        wind = data.get("wind") or {}
        if wind.get("kind") == "dryden":  # a base in still air (the tests' gravity check) draws no gust
            v, az = draws["gust_speed_m_s"], draws["gust_azimuth_rad"]
            wind.update(gust_peak=[v * math.cos(az), v * math.sin(az), 0.0], gust_start=draws["gust_start_s"],
                        gust_length=draws["gust_length_s"])

    @staticmethod
    def judge(config, scenario, result, draws):
        pos = np.linalg.norm(result.e1[:, :3], axis=1)
        window = result.t >= config.settle_s
        rms = float(np.sqrt(np.mean(pos[window] ** 2))) if window.any() else None
        m = {"position_max_m": float(pos.max()), "position_rms_m": rms, "tilt_max_deg": _tilt_deviation_deg(result),
             "stopped_at_s": _stop_time(result)}
        return _verdict(result, rms, m, [
            (m["position_max_m"] <= config.position_max_m,
             f"position error reached {m['position_max_m']:.3g} m (> {config.position_max_m:g} m)"),
            (m["tilt_max_deg"] <= config.tilt_max_deg,
             f"roll/pitch strayed {m['tilt_max_deg']:.3g} deg (> {config.tilt_max_deg:g} deg)")])


# --- step and turn: move some coordinates, hold the others -------------------------------------------

@TASKS.add
class Step:
    """A horizontal translation of ``distance_m`` in a random direction at zero attitude (full actuation:
    the attitude need not move).

    Score: settling time (s) of the position error's norm into ``band_m`` (censored at the run's
    end). Pass: completed, settled by ``settle_by_s``, roll and pitch within ``tilt_max_deg`` and yaw
    within ``yaw_max_deg`` of their reference throughout.
    """

    class Config(JudgeConfig):
        kind: Literal["step"] = "step"
        description: str = ""
        distance_m: PositiveReal = 1.0          # m
        band_m: PositiveReal = 0.02             # m
        settle_by_s: PositiveReal = 5.0         # s
        tilt_max_deg: PositiveReal = 10.0       # deg
        yaw_max_deg: PositiveReal = 10.0        # deg

    @staticmethod
    def draw(config, rng):
        return {"direction_rad": float(rng.uniform(0.0, 2.0 * math.pi))}

    @staticmethod
    def apply(config, data, draws):
        xi0 = data["initial"]["xi"]
        az = draws["direction_rad"]
        xi = list(data["reference"]["xi"])
        xi[0], xi[1] = xi0[0] + config.distance_m * math.cos(az), xi0[1] + config.distance_m * math.sin(az)
        data["reference"]["xi"] = xi

    @staticmethod
    def judge(config, scenario, result, draws):
        pos = np.linalg.norm(result.e1[:, :3], axis=1)
        settle = censored_settling(result.t, pos, config.band_m)
        yaw = float(np.degrees(np.max(np.abs(result.e1[:, 5]))))
        m = {"settling_s": settle, "tilt_max_deg": _tilt_deviation_deg(result), "yaw_max_deg": yaw,
             "overshoot_m": _overshoot(result, config.distance_m), "final_error_m": float(pos[-1]),
             "stopped_at_s": _stop_time(result)}
        return _verdict(result, settle, m, [
            (settle <= config.settle_by_s and pos[-1] <= config.band_m,
             f"position not within {config.band_m:g} m by {config.settle_by_s:g} s (settled at {settle:.3g} s)"),
            (m["tilt_max_deg"] <= config.tilt_max_deg,
             f"roll/pitch strayed {m['tilt_max_deg']:.3g} deg (> {config.tilt_max_deg:g} deg)"),
            (yaw <= config.yaw_max_deg, f"yaw strayed {yaw:.3g} deg (> {config.yaw_max_deg:g} deg)")])


def _overshoot(result, distance):
    """How far (m) the position passed its set-point along the step's direction (0 if it never did)."""
    d = result.x1d[-1, :3] - result.xi[0, :3]
    norm = np.linalg.norm(d)
    if norm == 0:
        return 0.0
    along = (result.xi[:, :3] - result.xi[0, :3]) @ (d / norm)
    return float(max(0.0, np.max(along) - norm))


@TASKS.add
class Turn:
    """A roll and pitch turn of ``angle_deg`` each (random signs) at a held position.

    Score: settling time (s) of the attitude error's norm into ``band_deg``. Pass: completed,
    settled by ``settle_by_s`` and the position within ``position_max_m`` of its hold throughout.
    """

    class Config(JudgeConfig):
        kind: Literal["turn"] = "turn"
        description: str = ""
        angle_deg: PositiveReal = 20.0          # deg, roll and pitch
        band_deg: PositiveReal = 0.5            # deg
        settle_by_s: PositiveReal = 5.0         # s
        position_max_m: PositiveReal = 0.05     # m
        #: deg: where given, the turn's size is drawn from it and its axis uniformly in the horizontal plane
        #: (roll = a cos(az), pitch = a sin(az)); None: ``angle_deg`` in roll and in pitch, random signs (v1)
        angle: Optional[Range] = None
        position_from_s: NonNegativeReal = 0.0  # s: the position bound holds from here on (0: from the start)

    @staticmethod
    def draw(config, rng):
        if config.angle is not None:
            return {"angle_deg": config.angle.draw(rng), "axis_azimuth_rad": float(rng.uniform(0.0, 2.0 * math.pi))}
        return {"roll_sign": float(rng.choice((-1.0, 1.0))), "pitch_sign": float(rng.choice((-1.0, 1.0)))}

    @staticmethod
    def apply(config, data, draws):
        xi = list(data["reference"]["xi"])
        if "angle_deg" in draws:
            a, az = math.radians(draws["angle_deg"]), draws["axis_azimuth_rad"]
            xi[3], xi[4] = a * math.cos(az), a * math.sin(az)
        else:
            a = math.radians(config.angle_deg)
            xi[3], xi[4] = draws["roll_sign"] * a, draws["pitch_sign"] * a
        data["reference"]["xi"] = xi

    @staticmethod
    def judge(config, scenario, result, draws):
        t = result.t
        att = np.degrees(np.linalg.norm(result.e1[:, 3:6], axis=1))
        held = t >= config.position_from_s
        pos = float(np.max(np.linalg.norm(result.e1[held, :3], axis=1))) if held.any() else 0.0
        settle = censored_settling(t, att, config.band_deg)
        m = {"settling_s": settle, "position_max_m": pos, "final_error_deg": float(att[-1]),
             "stopped_at_s": _stop_time(result)}
        return _verdict(result, settle, m, [
            (settle <= config.settle_by_s and att[-1] <= config.band_deg,
             f"attitude not within {config.band_deg:g} deg by {config.settle_by_s:g} s (settled at {settle:.3g} s)"),
            (pos <= config.position_max_m, f"position strayed {pos:.3g} m (> {config.position_max_m:g} m)")])


# --- helix -----------------------------------------------------------------------------------------

@TASKS.add
class Helix:
    """Table II's tool helix through the inverse kinematics, in light turbulence on a random mean wind.

    Score: RMS of the tool's position error (m) from ``from_s`` on. Pass: completed, that RMS at
    most ``rms_max_m`` and the largest tool position error (same window) at most ``max_m``.
    """

    class Config(JudgeConfig):
        kind: Literal["helix"] = "helix"
        description: str = ""
        mean_wind: Range = Range(low=0.0, high=3.0)   # m/s, horizontal, random direction
        from_s: NonNegativeReal = 2.5                 # s
        rms_max_m: PositiveReal = 0.02                # m
        max_m: PositiveReal = 0.05                    # m
        #: s: the largest-error bound's window starts here (None: at ``from_s``, as v1); later than
        #: ``from_s`` it judges the tracking, not the transient of the reference's own start
        max_from_s: Optional[NonNegativeReal] = None

    @staticmethod
    def draw(config, rng):
        return {"mean_wind_m_s": config.mean_wind.draw(rng), "wind_azimuth_rad": float(rng.uniform(0.0, 2.0 * math.pi))}

    @staticmethod
    def apply(config, data, draws):
        wind = data.get("wind") or {}
        if wind.get("kind") == "dryden":
            v, az = draws["mean_wind_m_s"], draws["wind_azimuth_rad"]
            wind["mean"] = [v * math.cos(az), v * math.sin(az), 0.0]

    @staticmethod
    def judge(config, scenario, result, draws):
        from ..metrics import tool_error

        window = result.t >= config.from_s
        m = {"stopped_at_s": _stop_time(result)}
        if not result.ok:
            return Judgement(Outcome.STOPPED, None, m, [f"{result.status}: {result.message}"])
        if not window.any():  # a suite's own from_s past the run
            return Judgement(Outcome.FAIL, None, m, ["no samples in the score's window"])
        pos, ang = tool_error(result.xi_e[window], result.xi_ed[window])
        rms = float(np.sqrt(np.mean(pos ** 2)))
        late = result.t[window] >= (config.from_s if config.max_from_s is None else config.max_from_s)
        m.update(tool_position_rms_m=rms, tool_position_max_m=float(pos[late].max()) if late.any() else 0.0,
                 tool_orientation_rms_deg=float(np.degrees(np.sqrt(np.mean(ang ** 2)))))
        return _verdict(result, rms, m, [
            (rms <= config.rms_max_m, f"tool position RMS {rms:.3g} m (> {config.rms_max_m:g} m)"),
            (m["tool_position_max_m"] <= config.max_m,
             f"tool position error reached {m['tool_position_max_m']:.3g} m (> {config.max_m:g} m)")])


# --- payload ---------------------------------------------------------------------------------------

@TASKS.add
class Payload:
    """A payload of random mass picked up at the tool at a random time, unknown to the controller.

    Score: recovery time (s): from the pick-up until the position error stays within ``band_m``
    (censored at the run's end); the body's position error, or with ``recover_on = "tool"`` the tool's.
    Pass: completed, recovered within ``recover_by_s``, the joints' largest error over the last
    ``final_window_s`` at most ``joint_max_rad``, the position error at the end within ``band_m`` and,
    where ``sag_max_rad`` is given, the joints' largest error from the pick-up on at most it.
    """

    class Config(JudgeConfig):
        kind: Literal["payload"] = "payload"
        description: str = ""
        mass: Range = Range(low=0.02, high=0.3)         # kg
        t_attach: Range = Range(low=2.0, high=4.0)      # s
        band_m: PositiveReal = 0.02                     # m
        recover_by_s: PositiveReal = 3.0                # s after the pick-up
        final_window_s: PositiveReal = 1.0              # s
        joint_max_rad: PositiveReal = 0.05              # rad
        #: whose position error the recovery and the final band judge: the body's (v1) or the tool's, which
        #: the payload hangs from and an aerial manipulator is flown for
        recover_on: Literal["body", "tool"] = "body"
        #: rad: the joints' largest error from the pick-up on (their sag under the unknown load; None: not judged)
        sag_max_rad: Optional[PositiveReal] = None

    @staticmethod
    def draw(config, rng):
        return {"mass_kg": config.mass.draw(rng), "t_attach_s": config.t_attach.draw(rng)}

    @staticmethod
    def apply(config, data, draws):
        payload = dict(data.get("payload") or {"inertia": [1e-5, 1e-5, 1e-5]})
        payload.update(mass=draws["mass_kg"], t_attach=draws["t_attach_s"])
        data["payload"] = payload

    @staticmethod
    def judge(config, scenario, result, draws):
        from ..metrics import tool_error

        t = result.t
        t0 = draws["t_attach_s"]
        if config.recover_on == "tool":
            pos = tool_error(result.xi_e, result.xi_ed)[0]
        else:
            pos = np.linalg.norm(result.e1[:, :3], axis=1)
        rec = censored_settling(t, pos, config.band_m, t0) if t[-1] > t0 else None
        last = t >= t[-1] - config.final_window_s
        joint = float(np.max(np.abs(result.e1[last, 6:8])))
        after = t >= t0
        sag = float(np.max(np.abs(result.e1[after, 6:8]))) if after.any() else None
        m = {"recovery_s": rec, "position_max_after_m": float(pos[after].max()) if after.any() else None,
             "joint_error_final_rad": joint, "final_position_error_m": float(pos[-1]), "stopped_at_s": _stop_time(result)}
        sag_checks = []
        if config.sag_max_rad is not None and sag is not None:  # (none: the run ended before the pick-up)
            m["joint_sag_rad"] = sag
            sag_checks = [(sag <= config.sag_max_rad,
                           f"the joints sagged {sag:.3g} rad after the pick-up (> {config.sag_max_rad:g} rad)")]
        return _verdict(result, rec, m, sag_checks + [
            (rec is not None and rec <= config.recover_by_s and pos[-1] <= config.band_m,
             ("tool " if config.recover_on == "tool" else "")
             + f"position not back within {config.band_m:g} m by {config.recover_by_s:g} s after the pick-up"
             + (f" (at {rec:.3g} s)" if rec is not None else "")),
            (joint <= config.joint_max_rad, f"joint error {joint:.3g} rad at the end (> {config.joint_max_rad:g} rad)")])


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
        from ..config import contact_substeps_needed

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
        from ..metrics import contact_samples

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
        from ..control.force import setpoint_series

        return setpoint_series(scenario.force_control, result.t, result.f_contact_meas, scenario.sensing.noise_force)

    @staticmethod
    def _more_checks(config, m):
        if "force_rms_error_n" not in m:
            return []
        return Slide._more_checks(config, m) + [
            (m["force_rms_error_n"] <= config.rms_max_n,
             f"force RMS error {m['force_rms_error_n']:.3g} N against the profile (> {config.rms_max_n:g} N)")]


#: A task section of a suite file: one of the registered task kinds.
TaskConfig = TASKS.config_union()
