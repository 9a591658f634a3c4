"""The checks made at every sample of a run, one kernel for both simulation paths."""

import numpy as np

from ..model.contact import surface_crossed
from ..model.chain.manipulator import FR_P_W7, FR_R_WB, tool_into
from ..core.kernel import kernel
from ..core.status import ATTACH_TOLERANCE, DIVERGENCE_LIMIT, SINGULARITY_COS, Stop

# the codes as plain integers, which Numba freezes as constants
_NONE, _NOT_FINITE, _TOO_LARGE, _SINGULAR = int(Stop.NONE), int(Stop.NOT_FINITE), int(Stop.TOO_LARGE), int(Stop.SINGULAR)


@kernel(inline=True)
def state_stop(y):
    """The :class:`~tiltquad.core.status.Stop` code of a state ``y = [xi, dxi, ...]`` (the first 16 are read).

    Not finite anywhere: NOT_FINITE; else any magnitude above the divergence limit: TOO_LARGE;
    else ``cos(theta) < SINGULARITY_COS`` (theta is entry 4 in both coordinate orders): SINGULAR.
    """
    finite = True
    big = False
    for i in range(16):
        if not np.isfinite(y[i]):
            finite = False
        elif abs(y[i]) > DIVERGENCE_LIMIT:
            big = True
    if not finite:
        return _NOT_FINITE
    if big:
        return _TOO_LARGE
    if np.cos(y[4]) < SINGULARITY_COS:
        return _SINGULAR
    return _NONE


@kernel(inline=True)
def carrying_at(t, t_attach):
    """Whether the payload is carried at sample time ``t`` (s): from the first sample at or after ``t_attach``."""
    return t >= t_attach - ATTACH_TOLERANCE


#: Ground contact codes of :func:`ground_stop` (a rotor i is ``ROTOR + i``).
NO_CONTACT, BODY, ELBOW, TOOL, ROTOR = 0, 1, 2, 3, 10


@kernel(inline=True)
def ground_stop(par, q, fr, rotors, z_ground, tool, point):
    """The first point of the vehicle at or below the ground ``z >= z_ground`` (z down) at the chain-order
    coordinates ``q`` (frames ``fr`` of :func:`~tiltquad.model.chain.manipulator.terms_into` at ``q``): its code
    (0: none) and its position in ``point[:3]`` (``point`` (6,): the tool's coordinates need the room).

    Points: the body origin, each rotor's centre (``rotors`` (n, 3) in F_B), the elbow (the end of
    link 1) and, with ``tool``, the tool tip (a run with contact surfaces leaves the tip to them: to
    land the tool on the ground, make the ground one of them).
    """
    for i in range(3):
        point[i] = q[i]
    if q[2] >= z_ground:
        return BODY
    for r in range(rotors.shape[0]):
        z = q[2]
        for j in range(3):
            z += fr[FR_R_WB + 2, j] * rotors[r, j]
        if z >= z_ground:
            for i in range(3):
                row = FR_R_WB + i
                point[i] = q[i] + fr[row, 0] * rotors[r, 0] + fr[row, 1] * rotors[r, 1] + fr[row, 2] * rotors[r, 2]
            return ROTOR + r
    if fr[FR_P_W7, 2] >= z_ground:
        for i in range(3):
            point[i] = fr[FR_P_W7, i]
        return ELBOW
    if not tool:
        return NO_CONTACT
    tool_into(par, fr, point)  # writes the tool's 6 coordinates; the position is the first 3
    if point[2] >= z_ground:
        return TOOL
    return NO_CONTACT


@kernel(inline=True)
def surface_stop(q, fr, rotors, surfaces, point):
    """The first part of the vehicle but the tool (the body origin, a rotor's centre, the elbow) behind a
    contact surface at the chain-order ``q`` (frames ``fr`` at ``q``): its code (:func:`ground_stop`'s;
    0: none) and its position in ``point[:3]``, the surface's index in ``point[3]``. Only the tool
    tip touches a surface; any other part crossing one is a crash.
    """
    for part in range(rotors.shape[0] + 2):  # each candidate is written to point[:3] and tested there
        if part == 0:
            code = BODY
            for i in range(3):
                point[i] = q[i]
        elif part == 1:
            code = ELBOW
            for i in range(3):
                point[i] = fr[FR_P_W7, i]
        else:
            r = part - 2
            code = ROTOR + r
            for i in range(3):
                row = FR_R_WB + i
                point[i] = q[i] + fr[row, 0] * rotors[r, 0] + fr[row, 1] * rotors[r, 1] + fr[row, 2] * rotors[r, 2]
        hit = surface_crossed(surfaces, point)
        if hit != 0:
            point[3] = hit - 1
            return code
    return NO_CONTACT
