"""The checks of a scenario that need physics or the machine, run once before a run: not in the
schema's validators, which run on every ``with_changes`` (every draw of a randomised environment's
reset, every run a campaign derives) and should only check what the file says.

- the contact surfaces: the plant step the stiffest contact needs, from the tool tip's effective mass
  (a Pinocchio model of the robot) and the integrator's stability region (docs/contact.md);
- the actuators' lags: a lag shorter than the plant's step diverges the integrator, not the vehicle;
- memory: the logs of a complete run must fit in this machine's memory.

:func:`preflight` raises :class:`~tiltquad.core.errors.ConfigError` naming the file (``source``) and the
field. It runs where a scenario comes from a file or a name (:func:`tiltquad.scenarios.load`), where a run is assembled (:func:`tiltquad.scenarios.assemble.simulation_arguments`),
and on every run a campaign or the benchmark checks before its first run. The contact check is kept
per robot, pose, integrator and surfaces: a randomised reset of one robot pays it once.
"""

import functools

import numpy as np

from ..core.errors import ConfigError


def preflight(scenario, source=""):
    """Check ``scenario`` (a :class:`~tiltquad.config.Scenario`) against physics and this machine;
    returns it, or raises :class:`~tiltquad.core.errors.ConfigError` (``source: field: reason``)."""
    for check in (_force_windows, _contact_step, _lag_step, _fits_in_memory):
        problem = check(scenario)
        if problem:
            raise ConfigError(f"{source}: {problem}" if source else problem)
    return scenario


def _force_windows(sc):
    """A force loop's tare that covers the whole run would leave the loop nothing to do."""
    fc = sc.force_control
    if fc.kind != "none" and fc.tare and fc.tare_time >= sc.duration:
        return (f"force_control.tare_time: {fc.tare_time:g} s covers the whole {sc.duration:g} s run (the loop does not "
                "latch while it tares): shorten it")
    return None


def _contact_step(sc):
    if not sc.contact.surfaces:
        return None
    n = sc.integrator.substeps
    for i, row, m_eff, f_n, need in _contact_needs(sc.plant_robot, tuple(sc.initial.xi), sc.integrator.method,
                                                    sc.sample_time, sc.contact):
        if need is None or need > n:
            fix = (f"set integrator.substeps >= {need} or lower it" if need is not None
                   else "lower it (no step count up to 1000 does)")
            return (f"contact.surfaces.{i}: stiffness {row[6]:g} N/m, dissipation {row[7]:g} s/m and friction "
                    f"{row[8]:g} (slip speed {row[9]:g} m/s) need a plant step the {sc.integrator.method} "
                    f"integrator cannot take with {n} step(s) per {sc.sample_time:g} s sample (the tool tip's "
                    f"effective mass is {m_eff:.3g} kg, loads up to {f_n:.3g} N; docs/contact.md): {fix}")
    return None


@functools.lru_cache(maxsize=256)
def _contact_needs(robot, xi, method, sample_time, contact):
    # (the robot, pose and contact section are frozen and hashable: a campaign or a randomised
    # environment of one robot computes them once)
    from .schema import contact_step_needs_of

    return tuple(contact_step_needs_of(robot, xi, method, sample_time, contact))


def _lag_step(sc):
    # A first-order lag of time constant tau integrated with a step h is stable for h < 2 tau (Euler,
    # RK2; RK4 to 2.79 tau): a shorter lag made the integrator, not the vehicle, diverge.
    n, h = sc.integrator.substeps, sc.sample_time / sc.integrator.substeps
    act = sc.plant_robot.actuators
    for name in ("motor_time_constant", "servo_time_constant", "joint_time_constant"):
        tau = getattr(act, name)
        if tau > 0 and h >= 1.9 * tau:
            need = int(np.ceil(sc.sample_time / (1.9 * tau) * (1 + 1e-12)))
            where = "plant.actuators" if getattr(sc.robot.actuators, name) != tau else "robot.actuators"
            fix = f"set integrator.substeps >= {need}" if need <= 1000 else "lengthen it or shorten sample_time"
            return (f"{where}.{name}: {tau:g} s is too short for the plant's step of {h:g} s "
                    f"({n} per {sc.sample_time:g} s sample; a lag needs a step under 1.9 times it): {fix}")
    return None


def _fits_in_memory(sc):
    from ..sim.result import check_fits

    try:
        check_fits(sc.samples, sc.robot.rotors.count, sc.sample_time)
    except ValueError as exc:
        return str(exc)
    return None
