"""The controller contract."""

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np


class ControlOutput(NamedTuple):
    """What a controller returns at one sample.

    Attributes
    ----------
    f_qm : ndarray, shape (8,)
        Demanded generalized force F_QM (N on x, y, z; N m on the angles).
    s : ndarray, shape (8,) or None
        The sliding variable S, where the law has one (logged).
    """

    f_qm: np.ndarray
    s: np.ndarray = None


class Controller(ABC):
    """Base class of all controllers.

    Rules:

    - The simulator calls :meth:`reset` once before a run, then
      :meth:`compute` once per sample, in time order, at ``t_k = k T_s``.
    - ``compute`` may update the controller's own state (an integral, a
      filter); it must not keep references to the arrays it is given.
    - The output is held (zero-order hold) until the next sample; the
      simulator allocates it to rotor speeds, tilts and joint torques.
    - A controller reads the robot only through the model it was given
      (usually a :class:`tiltquad.dynamics.Dynamics`), never the plant.

    Parameters
    ----------
    model : tiltquad.dynamics.Dynamics
        The controller's model of the robot: ``mass_and_bias(xi, dxi)``.
    """

    def __init__(self, model):
        self.model = model
        self.sample_time = None

    def reset(self, sample_time):
        """Clear internal state before a run sampled every ``sample_time`` s."""
        self.sample_time = float(sample_time)

    @abstractmethod
    def compute(self, t, xi, dxi, ref):
        """Control at time ``t`` (s) for state ``xi, dxi`` (8,) and reference ``ref``.

        Parameters
        ----------
        t : float
        xi, dxi : ndarray, shape (8,)
        ref : tiltquad.reference.ReferenceSample

        Returns
        -------
        ControlOutput
        """


def gain_vector(value, name):
    """A diagonal gain as an array (8,) from a scalar or 8 values; raises ValueError naming ``name``."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(8, float(arr))
    if arr.shape != (8,):
        raise ValueError(f"{name}: expected a scalar or 8 values, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name}: gains must be finite and > 0, got {arr.tolist()}")
    return arr
