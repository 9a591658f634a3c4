"""The task kinds of free flight: hover in a gust, a step, a turn, the helix at the tool, a payload's pick-up."""

import math
from typing import Literal, Optional

import numpy as np

from ...core.numbers import NonNegativeReal, PositiveReal
from ..judging import JudgeConfig, Judgement, Outcome, _stop_time, _tilt_deviation_deg, _verdict, censored_settling
from .base import TASKS, Range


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
        from ...analysis.metrics import tool_error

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
        from ...analysis.metrics import tool_error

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
