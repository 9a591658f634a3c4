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
    """One logged signal: column labels (None: numbered), width (or ROTORS), unit, description."""

    labels: tuple
    width: object
    unit: str
    description: str


def _signal(labels, unit, description, width=None):
    return Signal(labels, len(labels) if width is None else width, unit, description)


#: Every logged signal, in log order, one row per sample: the one table both loops, the files
#: (NPZ, CSV, MAT) and the reports read.
SIGNALS = {
    "t": Signal((), 0, "s", "sample time"),
    "xi": _signal(COORDS, "m, rad", "generalized coordinates"),
    "dxi": _signal(COORDS, "m/s, rad/s", "generalized velocities"),
    "x1d": _signal(COORDS, "m, rad", "joint-space reference"),
    "dx1d": _signal(COORDS, "m/s, rad/s", "reference velocity"),
    "ddx1d": _signal(COORDS, "m/s^2, rad/s^2", "reference acceleration"),
    "e1": _signal(COORDS, "m, rad", "tracking error x1d - xi"),
    "s": _signal(COORDS, "m/s, rad/s (ADRC: m/s^2, rad/s^2)", "the law's own signal: the sliding variable "
                 "K1 e1 + e2 (BC, SMC, BSTSMC), the observer's disturbance estimate sigma_hat (ADRC), NaN for a law "
                 "without one"),
    "f_qm": _signal(COORDS, "N, N m", "demanded generalized force F_QM"),
    "f_qm_achieved": _signal(COORDS, "N, N m", "generalized force the allocation could achieve: its commands after "
                             "the limits, by the controller's rotor model at the measured attitude"),
    "f_qm_delivered": _signal(COORDS, "N, N m", "generalized force the actuators delivered (after their lags), by "
                              "the plant's rotors at the true attitude"),
    "f_q": _signal(WRENCH, "N, N m", "demanded body wrench F_Q in F_B"),
    "w": _signal(None, "rad/s", "rotor speeds commanded", ROTORS),
    "alpha": _signal(None, "rad", "rotor tilt angles commanded", ROTORS),
    "tau": _signal(JOINTS, "N m", "joint torques commanded"),
    "wind": _signal(("x", "y", "z"), "N", "wind force in F_W"),
    "xi_e": _signal(TOOL, "m, rad", "tool coordinates (position in F_W, Z-Y-X Euler)"),
    "xi_ed": _signal(TOOL, "m, rad", "tool coordinates of the reference x1d"),
    "w_act": _signal(None, "rad/s", "rotor speeds delivered by the actuators", ROTORS),
    "alpha_act": _signal(None, "rad", "tilt angles delivered by the actuators", ROTORS),
    "tau_act": _signal(JOINTS, "N m", "joint torques delivered"),
    "sat_w": _signal(None, "1", "1 where a rotor speed command is at its range's end", ROTORS),
    "sat_alpha": _signal(None, "1", "1 where a tilt command is at its range's end or moves its servo at the rate "
                         "limit", ROTORS),
    "sat_tau": _signal(JOINTS, "1", "1 where a joint torque command is at its limit"),
    "alloc_status": _signal(("code",), "1", "the allocation's return code (0: exact; 1: a fallback was used)"),
    "xi_meas": _signal(COORDS, "m, rad", "coordinates as the controller measured them"),
    "dxi_meas": _signal(COORDS, "m/s, rad/s", "rates as the controller measured them"),
    "f_contact": _signal(("x", "y", "z"), "N", "force the contact surfaces exert on the tool tip, in F_W (0: no contact)"),
    "f_contact_meas": _signal(("x", "y", "z"), "N", "that force as the force sensor measured it (noise, delay)"),
    "f_contact_range": _signal(("least", "peak"), "N", "smallest and largest magnitude of the contact force at the "
                               "integrator's steps since the last sample, this sample's included: an impact or a "
                               "loss of contact shorter than a sample shows here (one step per sample: |f_contact|)"),
}
