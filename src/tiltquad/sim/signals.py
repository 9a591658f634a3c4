"""The logged signals, declared once: each one's column labels, width, unit and description.

Both loops log them, the result files (:mod:`tiltquad.sim.store`: Parquet, CSV, MAT) name their
columns by them and the reports read them.
"""

from typing import NamedTuple

COORDS = ("x", "y", "z", "phi", "theta", "psi", "q1", "q2")
TOOL = ("x", "y", "z", "phi", "theta", "psi")
WRENCH = ("fx", "fy", "fz", "mx", "my", "mz")
JOINTS = ("tau1", "tau2")
#: The width of a signal with one column per rotor.
ROTORS = "rotors"


class Signal(NamedTuple):
    """One logged signal: column labels (None: numbered), width (or ROTORS), unit, description, and
    its ``source``: the array of the compiled loop's :class:`~tiltquad.sim.workspace.Work` that holds
    the sample's value when the loop logs it (the Python loop logs the value of the same name)."""

    labels: tuple
    width: object
    unit: str
    description: str
    source: str


def _signal(source, labels, unit, description, width=None):
    return Signal(labels, len(labels) if width is None else width, unit, description, source)


#: Every logged signal, in log order, one row per sample: the one table both loops, the files
#: (NPZ, CSV, MAT) and the reports read.
SIGNALS = {
    "t": Signal((), 0, "s", "sample time", None),
    "xi": _signal("xi", COORDS, "m, rad", "generalized coordinates"),
    "dxi": _signal("dxi", COORDS, "m/s, rad/s", "generalized velocities"),
    "x1d": _signal("r_x", COORDS, "m, rad", "joint-space reference"),
    "dx1d": _signal("r_dx", COORDS, "m/s, rad/s", "reference velocity"),
    "ddx1d": _signal("r_ddx", COORDS, "m/s^2, rad/s^2", "reference acceleration"),
    "e1": _signal("e1", COORDS, "m, rad", "tracking error x1d - xi"),
    "s": _signal("s_log", COORDS, "m/s, rad/s (ADRC: m/s^2, rad/s^2)", "the law's own signal: the sliding variable "
                 "K1 e1 + e2 (BC, SMC, BSTSMC), the observer's disturbance estimate sigma_hat (ADRC), NaN for a law "
                 "without one"),
    "f_qm": _signal("f_qm", COORDS, "N, N m", "demanded generalized force F_QM"),
    "f_qm_push": _signal("pushed", COORDS, "N, N m", "generalized force the force loop added to the law's F_QM "
                         "(f_qm less the law's own; 0 without a force loop, before its first contact and in the "
                         "environments' wrench and actuator modes)"),
    "f_qm_achieved": _signal("total", COORDS, "N, N m", "generalized force the allocation could achieve: its commands after "
                             "the limits, by the controller's rotor model at the measured attitude"),
    "f_qm_delivered": _signal("f_del", COORDS, "N, N m", "generalized force the actuators delivered (after their lags), by "
                              "the plant's rotors at the true attitude"),
    "f_q": _signal("wrench", WRENCH, "N, N m", "demanded body wrench F_Q in F_B"),
    "w": _signal("w", None, "rad/s", "rotor speeds commanded", ROTORS),
    "alpha": _signal("alpha", None, "rad", "rotor tilt angles commanded", ROTORS),
    "tau": _signal("tau", JOINTS, "N m", "joint torques commanded"),
    "wind": _signal("wind_log", ("x", "y", "z"), "N", "wind force in F_W"),
    "xi_e": _signal("tool_log", TOOL, "m, rad", "tool coordinates (position in F_W, Z-Y-X Euler)"),
    "xi_ed": _signal("r_tool", TOOL, "m, rad", "tool coordinates of the reference x1d"),
    "w_act": _signal("w_del", None, "rad/s", "rotor speeds delivered by the actuators", ROTORS),
    "alpha_act": _signal("a_del", None, "rad", "tilt angles delivered by the actuators", ROTORS),
    "tau_act": _signal("tau_del", JOINTS, "N m", "joint torques delivered"),
    "sat_w": _signal("sat_w", None, "1", "1 where a rotor speed command is at its range's end", ROTORS),
    "sat_alpha": _signal("sat_a", None, "1", "1 where a tilt command is at its range's end or moves its servo at the rate "
                         "limit", ROTORS),
    "sat_tau": _signal("sat_t", JOINTS, "1", "1 where a joint torque command is at its limit"),
    "control_updated": _signal("updated", ("flag",), "1", "1 where the controller's law updated its output at this "
                               "sample, 0 where the output of an earlier update was held (a law with a period); in the "
                               "environments' wrench and actuator modes, 1 where a new command came"),
    "alloc_status": _signal("alloc_log", ("code",), "1", "the allocation's return code (0: exact; 1: a fallback was used)"),
    "xi_meas": _signal("xm", COORDS, "m, rad", "coordinates as the controller measured them"),
    "dxi_meas": _signal("dxm", COORDS, "m/s, rad/s", "rates as the controller measured them"),
    "f_contact": _signal("f_c", ("x", "y", "z"), "N", "force the contact surfaces exert on the tool tip, in F_W (0: no contact)"),
    "f_contact_meas": _signal("f_m", ("x", "y", "z"), "N", "that force as the force sensor measured it (noise, delay)"),
    "f_contact_range": _signal("range_log", ("least", "peak"), "N", "smallest and largest magnitude of the contact force at the "
                               "integrator's steps since the last sample, this sample's included: an impact or a "
                               "loss of contact shorter than a sample shows here (one step per sample: |f_contact|)"),
}
