"""The controller contract, and controllers whose law is a compiled kernel.

Two ways to write a controller:

- a :class:`Controller` subclass with a Python ``compute``: anything goes, on the Python path;
- a compiled law of :data:`tiltquad.kernel.CONTROLLER_SIGNATURE` wrapped in a
  :class:`CompiledController`: the same function runs on both paths, inside the compiled
  loop at full speed (``examples/compiled_controller.py``). The built-in controllers are
  written this way.
"""

import inspect
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from ..kernel import CONTROLLER_INPUTS, CONTROLLER_SIGNATURE, LAW_RAISED, contiguous, first_class, guarded
from ..numbers import Strict as _Strict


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
    - ``compute`` may take a keyword argument ``achieved``: the generalized force
      (8,) the actuators could achieve at the previous sample (the allocation's
      commands after the actuator limits, mapped back with the attitude the
      controller measured), less what a force loop added to the law's output at that
      sample (the law is given its own share); None at the first sample. A ``compute``
      without that argument is called without it: an anti-windup scheme or a
      disturbance observer needs it, other laws not.
    - The output is held (zero-order hold) until the next sample; the
      simulator allocates it to rotor speeds, tilts and joint torques.
    - A controller reads the robot only through the model it was given
      (usually a :class:`tiltquad.dynamics.Dynamics`), never the plant.

    Parameters
    ----------
    model : tiltquad.dynamics.Dynamics
        The controller's model of the robot: ``mass_and_bias(xi, dxi)``.
    """

    #: Whether ``compute`` takes the ``achieved`` keyword (set for each subclass).
    takes_achieved = False

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.takes_achieved = "achieved" in inspect.signature(cls.compute).parameters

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


class ControllerPack(NamedTuple):
    """A compiled controller as the compiled loop holds it: its law, parameters and state arrays, and
    ``contact_at`` (:attr:`CompiledController.contact_at`, -1: none)."""

    law: object
    params: np.ndarray
    state: np.ndarray
    contact_at: int


class CompiledController(Controller):
    """A controller whose law is a compiled kernel; it runs inside the compiled loop.

    The law (write it with :func:`tiltquad.kernel.controller_law`) is::

        law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, params, state, f_qm, s) -> int

    with ``t`` the sample time and ``Ts`` the sample period (s); ``xi, dxi`` (8,) what the
    controller measures (m, rad; m/s, rad/s); ``x1d, dx1d, ddx1d`` (8,) the reference;
    ``M`` (8, 8) and ``h = V dxi + G`` (8,) of the controller's model at the measured state
    (kg, kg m, kg m^2; N, N m); ``achieved`` (8,) the generalized force the actuators could
    achieve at the previous sample, less a force loop's push (all of it for a law with
    :attr:`contact_at`; zeros at the first); ``params`` (p,) the law's constants;
    ``state`` (m,) its own state, updated in place; outputs ``f_qm`` (8,) F_QM (N, N m) and ``s``
    (8,) a signal to log (the sliding variable, or NaN). It returns 0, or non-zero to stop the
    run as failed. Everything is in the paper's coordinate order; it must not raise.

    Parameters
    ----------
    model : tiltquad.dynamics.Dynamics
    law : compiled function of :data:`~tiltquad.kernel.CONTROLLER_SIGNATURE`
    params : array_like (p,)
    state : array_like (m,)
        The state at the start of every run (copied at :meth:`reset`).
    checked : bool
        A law that is not tiltquad's own always runs behind a guard, so that a raise stops the run
        as ``control_failed`` (the law raised) instead of passing unseen
        (:func:`tiltquad.kernel.guarded`); ``checked`` also compiles it with bounds checks, so that
        an index out of bounds does the same instead of corrupting memory. ``False`` drops the
        bounds checks of a law you trust (a little faster).
    """

    law = None
    #: Where the law takes the contact force a force loop balances: -1 (the default), it does not, and
    #: ``achieved`` is the law's own share (the generalized force its commands achieve, less what a force
    #: loop added: what an anti-windup law conditions on). An offset ``k`` into ``state``: before every
    #: call the loop writes there (8,) (N, N m) what the force loop's action answers: the measured normal
    #: force ``n (n . f_m)`` in the rows of x, y, z (the push balances it) and the measured force's
    #: moments ``(J_E^T f_m)[3:8]`` in the rows of the angles and joints (the loop's reaction term
    #: cancels them); ``J_E`` (3, 8) the tool tip's Jacobian at the measured state by the controller's
    #: model, ``f_m`` (3,) the force sensor's reading, ``n`` the loop's normal; zeros without a force
    #: loop or before its first contact. And ``achieved`` is the whole of what the commands achieve, the
    #: loop's push included. A disturbance observer needs both to leave the force loop its axis: the push
    #: and what it balances are known, not disturbances to cancel; the force along the surface
    #: (friction) is left to the law (the ADRC, docs/adrc.md). The loop writes there and nowhere else.
    contact_at = -1

    @classmethod
    def configured(cls, values):
        """``cls.Config`` of these keyword values, the section's defaults for the rest: the one list of a
        built-in law's gains, their units and their checks. ValueError naming ``controller.<field>``."""
        from pydantic import ValidationError

        from ..validation import format_validation_error

        try:
            return cls.Config(**values)
        except ValidationError as exc:  # (a TypeError for a keyword the section lacks would say less)
            raise ValueError("controller." + format_validation_error(exc).splitlines()[0]) from None

    @classmethod
    def from_config(cls, config, model, base_dir=None):
        """The controller of a scenario's ``[controller]`` section (``cls.Config``, checked): a built-in
        law's keyword arguments are its ``Config``'s fields, by name (``base_dir``: for a section that
        names files)."""
        return cls(model, **{name: getattr(config, name) for name in type(config).model_fields if name != "kind"})

    def __init__(self, model, law=None, params=(), state=(), checked=True):
        super().__init__(model)
        law = law if law is not None else type(self).law
        ours = (getattr(getattr(law, "py_func", None), "__module__", "") or "").startswith("tiltquad.")
        self.law = law if ours else guarded(law, CONTROLLER_SIGNATURE, boundscheck=bool(checked), inputs=CONTROLLER_INPUTS)
        #: The law's return code at the last :meth:`compute` (0: it succeeded).
        self.code = 0
        self.function = first_class(self.law, CONTROLLER_SIGNATURE)
        self.params = contiguous(np.atleast_1d(np.asarray(params, dtype=float)) if len(params) else np.zeros(1),
                                 name="controller.params")
        initial = np.asarray(state, dtype=float).ravel()
        self.initial_state = contiguous(initial if initial.size else np.zeros(1), name="controller.state")
        self.state = self.initial_state.copy()

    def reset(self, sample_time):
        super().reset(sample_time)
        self.state = self.initial_state.copy()

    def pack(self):
        """The :class:`ControllerPack` the compiled loop runs (its state is this controller's, in place)."""
        return ControllerPack(self.function, self.params, self.state, int(self.contact_at))

    def compute(self, t, xi, dxi, ref, achieved=None):
        xi = contiguous(xi, (8,), "xi")
        dxi = contiguous(dxi, (8,), "dxi")
        M, h = self.model.mass_and_bias(xi, dxi)
        f_qm, s = np.empty(8), np.full(8, np.nan)
        ach = np.zeros(8) if achieved is None else contiguous(achieved, (8,), "achieved", finite=False)
        code = self.law(float(t), self.sample_time, xi, dxi, contiguous(ref.x1d, (8,), "x1d"),
                        contiguous(ref.dx1d, (8,), "dx1d"), contiguous(ref.ddx1d, (8,), "ddx1d"),
                        np.ascontiguousarray(M, dtype=float), np.ascontiguousarray(h, dtype=float), ach, self.params,
                        self.state, f_qm, s)
        self.code = int(code)
        if code != 0:
            f_qm[:] = np.nan
        return ControlOutput(f_qm, s)


def per_coordinate(value):
    """A gain the section checked (a scalar or 8 values) as an array (8,), one value per coordinate."""
    return np.array(np.broadcast_to(np.asarray(value, dtype=float), (8,)))
