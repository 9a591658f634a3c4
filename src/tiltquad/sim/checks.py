"""The checks made at every sample of a run, one kernel for both simulation paths."""

import numpy as np

from ..kernel import kernel
from ..status import ATTACH_TOLERANCE, DIVERGENCE_LIMIT, SINGULARITY_COS, Stop

# the codes as plain integers, which Numba freezes as constants
_NONE, _NOT_FINITE, _TOO_LARGE, _SINGULAR = int(Stop.NONE), int(Stop.NOT_FINITE), int(Stop.TOO_LARGE), int(Stop.SINGULAR)


@kernel(inline=True)
def state_stop(y):
    """The :class:`~tiltquad.status.Stop` code of a state ``y = [xi, dxi, ...]`` (the first 16 are read).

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
