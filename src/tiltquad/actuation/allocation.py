"""Allocation: the body wrench the controller asks for, turned into rotor speeds and tilts.

The contract (:class:`Allocator`): ``allocate(wrench_B, w_now, alpha_now) -> (w, alpha)``,
with ``w_now``/``alpha_now`` the speeds and tilts the actuators deliver at this sample (what a
rate-limited allocation can move from; NaN, or None, where unknown: at the first sample). A compiled allocation
(:class:`CompiledAllocation`) is a kernel of :data:`tiltquad.core.kernel.ALLOCATION_SIGNATURE` with
its parameter and data arrays: both simulation paths call it. Each method is one registered
class (``[allocation] method = ...`` in a scenario).
"""

from typing import Literal, NamedTuple

import numpy as np

from ..core.kernel import ALLOCATION_SIGNATURE, contiguous, first_class, kernel, shipped_allocation_law
from ..core.numbers import Strict as _Strict


class Allocator:
    """Base class of allocations: ``allocate(wrench_B (6,), w_now (n,) | None, alpha_now (n,) | None)``
    returns ``(w (n,) rad/s, alpha (n,) rad)``, the commands before the actuator limits clip them."""

    def allocate(self, wrench_B, w_now=None, alpha_now=None):
        raise NotImplementedError


class AllocationPack(NamedTuple):
    """A compiled allocation as the compiled loop holds it: its law and arrays."""

    law: object
    params: np.ndarray
    data: np.ndarray


class CompiledAllocation(Allocator):
    """An allocation law (a kernel) with its parameters (p,) and data (r, c): runs on both paths.

    Parameters
    ----------
    law : compiled function of :data:`~tiltquad.core.kernel.ALLOCATION_SIGNATURE`
    n_rotors : int
    params : array_like (p,)
    data : array_like (r, c)
    """

    def __init__(self, law, n_rotors, params=(), data=None):
        self.law = law
        self.function = first_class(law, ALLOCATION_SIGNATURE)
        self.n = int(n_rotors)
        self.params = contiguous(np.atleast_1d(np.asarray(params, dtype=float)) if len(params) else np.zeros(1),
                                 name="allocation.params", finite=False)
        self.data = contiguous(np.zeros((1, 1)) if data is None else data, name="allocation.data", finite=False)
        if self.data.ndim != 2:
            raise ValueError(f"allocation.data: need a 2-D array, got shape {self.data.shape}")

    def pack(self):
        """The :class:`AllocationPack` the compiled loop runs."""
        return AllocationPack(self.function, self.params, self.data)

    def allocate(self, wrench_B, w_now=None, alpha_now=None):
        n = self.n
        w_now = np.full(n, np.nan) if w_now is None else contiguous(w_now, (n,), "w_now", finite=False)
        alpha_now = np.full(n, np.nan) if alpha_now is None else contiguous(alpha_now, (n,), "alpha_now", finite=False)
        w, alpha = np.empty(n), np.empty(n)
        #: The law's return code of the last call (0: exact; see the law).
        self.status = int(self.law(contiguous(wrench_B, (6,), "wrench", finite=False), w_now, alpha_now, self.params,
                                   self.data, w, alpha))
        return w, alpha


@kernel(inline=True)
def pinv_pair(data, r0, wrench, i):
    """Rotor ``i``'s pair ``(s, c)`` of ``F_w = pinv(A_c) F_Q``, with ``pinv(A_c)^T`` (6, 2n) in ``data[r0:r0 + 6]``."""
    s, c = 0.0, 0.0
    for j in range(6):
        s += data[r0 + j, 2 * i] * wrench[j]
    for j in range(6):
        c += data[r0 + j, 2 * i + 1] * wrench[j]
    return s, c


@kernel(inline=True)
def speed_and_tilt(s, c):
    """``(w, alpha)`` of a rotor's pair ``(s, c) = w^2 (sin alpha, cos alpha)`` (Eq. 36): rad/s, rad."""
    return np.sqrt(np.hypot(s, c)), np.arctan2(s, c)


@shipped_allocation_law
def pinv_law(wrench, w_now, alpha_now, params, data, w, alpha):
    """Pseudo-inverse allocation (Eqs. 34-36): ``F_w = pinv(A_c) F_Q``, ``data = pinv(A_c)^T`` (6, 2n).

    ``w_i^2 = hypot(F_w[2i], F_w[2i+1])`` and ``alpha_i = atan2(F_w[2i], F_w[2i+1])``, so that
    ``A_c F_w(w, alpha) = F_Q`` exactly; the limits are not looked at.
    """
    for i in range(w.shape[0]):
        s, c = pinv_pair(data, 0, wrench, i)
        w[i], alpha[i] = speed_and_tilt(s, c)
    return 0


class PseudoInverse(CompiledAllocation):
    """The paper's pseudo-inverse allocation of one rotor model (:class:`~tiltquad.actuation.Actuation`)."""

    class Config(_Strict):
        """The paper's pseudo-inverse allocation (Eqs. 34-36): exact, blind to the actuator limits."""

        method: Literal["pinv"] = "pinv"

    def __init__(self, actuation):
        super().__init__(pinv_law, actuation.rotors.count, data=actuation.A_c_pinv.T)
        self.actuation = actuation

    @classmethod
    def from_config(cls, config, actuation, actuators, sample_time=1e-3):
        return cls(actuation)
