"""The controller contract, and controllers whose law is a compiled kernel.

Two ways to write a controller:

- a :class:`Controller` subclass with a Python ``compute``: anything goes, on the Python path;
- a compiled law of :data:`tiltquad.core.kernel.CONTROLLER_SIGNATURE` wrapped in a
  :class:`CompiledController`: the same function runs on both paths, inside the compiled
  loop at full speed (``examples/compiled_controller.py``). The built-in controllers are
  written this way.
"""

import functools
import inspect
from abc import ABC
from enum import Enum
from typing import NamedTuple, Optional

import numpy as np
from pydantic import Field

from ..core.kernel import CONTROLLER_INPUTS, CONTROLLER_SIGNATURE, contiguous, first_class, guarded
from ..core.numbers import PositiveReal, Strict as _Strict


class Output(str, Enum):
    """What a controller's law commands: a generalized force through the allocation, or the actuators."""

    #: F_QM (8,) (N, N m): mapped to the body wrench and joint torques, allocated to rotor speeds and tilts.
    FORCE = "force"
    #: The actuators' commands directly (an MPC's kind): rotor speeds (n,) rad/s, tilts (n,) rad, joint
    #: torques (2,) N m, limited by the actuators' ranges; no F_QM, no allocation.
    ACTUATORS = "actuators"


class ControlOutput(NamedTuple):
    """What a controller of :attr:`Output.FORCE` returns at one update.

    Attributes
    ----------
    f_qm : ndarray, shape (8,)
        Demanded generalized force F_QM (N on x, y, z; N m on the angles).
    s : ndarray, shape (8,) or None
        The sliding variable S, where the law has one (logged).
    """

    f_qm: np.ndarray
    s: np.ndarray = None


class ActuatorCommand(NamedTuple):
    """What a controller of :attr:`Output.ACTUATORS` returns at one update.

    Attributes
    ----------
    w : ndarray, shape (n,)
        Rotor speeds (rad/s), one per rotor.
    alpha : ndarray, shape (n,)
        Tilt angles (rad).
    tau : ndarray, shape (2,)
        Joint torques (N m).
    s : ndarray, shape (8,) or None
        A signal of the law's own to log (NaN: none).
    """

    w: np.ndarray
    alpha: np.ndarray
    tau: np.ndarray
    s: np.ndarray = None


class ControlInput(NamedTuple):
    """Everything a loop hands a controller at an update, declared once: a law names in
    :attr:`Controller.reads` which of the optional fields it reads (the others are None).

    Attributes
    ----------
    t : float
        The sample's time (s).
    xi, dxi : ndarray, shape (8,)
        The coordinates and rates as the controller measures them (m, rad; m/s, rad/s), its own copies.
    ref : tiltquad.model.reference.ReferenceSample
        The reference at ``t`` (a force loop's shaping included).
    achieved : ndarray, shape (8,) or None
        Optional (``"achieved"``): the generalized force (N, N m) the actuators could achieve at the
        previous sample (the commands after the limits, by the controller's rotor model at the attitude
        it measured), less what a force loop added (all of it for a law that reads ``contact``); None at
        the first sample.
    f_contact : ndarray, shape (3,) or None
        Optional (``"f_contact"``): the contact force at the tool as the force sensor reads it (N, F_W).
    contact : ndarray, shape (8,) or None
        Optional (``"contact"``): the generalized force of the contact a force loop balances (N, N m):
        the measured normal force ``n (n . f_m)`` in the rows of x, y, z (the loop's push balances it)
        and the measured force's moments ``(J_E^T f_m)[3:8]`` in the rows of the angles and joints (the
        loop's reaction term cancels them), with ``J_E`` (3, 8) the tool's Jacobian at the measured
        state by the controller's model and ``n`` the loop's normal; zeros without a force loop or
        before its first contact. A law that reads it is given the whole of what was achieved as
        ``achieved``, the loop's push included: a disturbance observer needs both to leave the force
        loop its axis (the push and what it balances are known, not disturbances to cancel; the force
        along the surface, friction, is left to the law: the ADRC, docs/adrc.md).
    preview : tiltquad.model.reference.ReferenceTable or None
        Optional (``"preview"``): the run's whole reference on its sample grid (rows ``k = t / T_s``
        on; a force loop's shaping is not in it), for a law that plans ahead (an MPC).
    """

    t: float
    xi: np.ndarray
    dxi: np.ndarray
    ref: object
    achieved: np.ndarray = None
    f_contact: np.ndarray = None
    preview: object = None
    contact: np.ndarray = None


#: The fields of :class:`ControlInput` a law may declare in :attr:`Controller.reads`.
OPTIONAL_INPUTS = ("achieved", "f_contact", "preview", "contact")
#: Those the default :meth:`Controller.update` hands ``compute`` as keywords (the others: override ``update``).
COMPUTE_INPUTS = ("achieved", "contact")


class Controller(ABC):
    """Base class of all controllers.

    Rules:

    - The simulator calls :meth:`reset` once before a run, then :meth:`update` at every ``period``:
      at ``t_k = k T_s`` for ``k = 0, m, 2m, ...`` with ``m = period / T_s`` (every sample when
      ``period`` is None), in time order. Between updates the last output is held (zero-order hold)
      and the log's ``control_updated`` is 0.
    - :meth:`update` takes one :class:`ControlInput`; the class declares the optional inputs it
      reads in :attr:`reads` (the loop fills only those). The default :meth:`update` calls
      ``compute(t, xi, dxi, ref)``, with ``achieved=`` and ``contact=`` when they are declared
      (:data:`COMPUTE_INPUTS`): a law written as ``compute`` need not know the record.
    - :attr:`output` says what the law returns: :attr:`Output.FORCE`, a :class:`ControlOutput` whose
      F_QM the simulator maps to the body wrench and allocates to rotor speeds and tilts; or
      :attr:`Output.ACTUATORS`, an :class:`ActuatorCommand` the actuators take directly.
    - ``update`` may change the controller's own state (an integral, a filter); it must not keep
      references to the arrays it is given.
    - A controller reads the robot only through the model it was given
      (usually a :class:`tiltquad.model.dynamics.Dynamics`), never the plant.

    Parameters
    ----------
    model : tiltquad.model.dynamics.Dynamics
        The controller's model of the robot: ``mass_and_bias(xi, dxi)``.
    """

    #: The optional :class:`ControlInput` fields the law reads (:data:`OPTIONAL_INPUTS`).
    reads = ()
    #: The law's period (s): a whole multiple of the run's sample time, or None (every sample).
    period = None
    #: What the law commands (:class:`Output`).
    output = Output.FORCE
    #: The law's return code at the last update (0: it succeeded; a compiled law's own code).
    code = 0
    #: Keywords of :attr:`COMPUTE_INPUTS` the class's ``compute`` takes by design without reading them
    #: (given zeros then: :class:`CompiledController`'s ``contact``).
    _compute_optional = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        name = cls.__qualname__
        if isinstance(cls.reads, str) or not all(isinstance(r, str) for r in cls.reads):
            raise TypeError(f"{name}.reads: a tuple of input names such as ('achieved',), got {cls.reads!r}")
        unknown = [r for r in cls.reads if r not in OPTIONAL_INPUTS]
        if unknown:
            raise TypeError(f"{name}.reads: unknown input {unknown[0]!r}; a law may read {', '.join(OPTIONAL_INPUTS)}")
        try:
            cls.output = Output(cls.output)
        except ValueError:
            raise TypeError(f"{name}.output: {cls.output!r} is not one of {', '.join(repr(o.value) for o in Output)} "
                            f"(tiltquad.control.Output)") from None
        if cls.update is not Controller.update:
            return
        # The default update hands compute the inputs it takes as keywords: a law that reads more reads the
        # record (update), and a compute written for a keyword without declaring it would see None for ever.
        # Both are said at the class statement, not found in a run's numbers.
        record_only = [r for r in cls.reads if r not in COMPUTE_INPUTS]
        if record_only:
            raise TypeError(f"{name}.reads: {record_only[0]!r} is handed to update(u) as u.{record_only[0]}, not to "
                            f"compute: override update")
        params = inspect.signature(cls.compute).parameters
        anything = any(p.kind is p.VAR_KEYWORD for p in params.values())
        for field in COMPUTE_INPUTS:
            if field in params and field not in cls.reads and field not in cls._compute_optional:
                raise TypeError(f"{name}.compute takes {field!r}: declare it in reads (reads = ({field!r},)) so that "
                                f"the loop hands it over")
            if field in cls.reads and field not in params and not anything:
                raise TypeError(f"{name}.compute takes no {field!r}, which the class reads (reads = {cls.reads!r}): "
                                f"add the keyword, or declare reads without it")

    def __init__(self, model):
        self.model = model
        self.sample_time = None
        #: Samples per update (``period / sample_time``), set by :meth:`reset`.
        self.every = 1

    def reset(self, sample_time):
        """Clear internal state before a run sampled every ``sample_time`` s (ValueError naming
        ``controller.period`` when the period is not a whole multiple of it)."""
        self.sample_time = float(sample_time)
        self.every = samples_per_update(self.period, self.sample_time)

    def configured(self, values):
        """``Config`` of these keyword values, the section's defaults for the rest: the one list of a
        law's gains, their units and their checks; it sets the law's :attr:`period` (a field
        of every section, :class:`LawConfig`); for a class with a ``Config``. ValueError naming ``controller.<field>``."""
        from pydantic import ValidationError

        from ..core.validation import format_validation_error

        try:
            config = type(self).Config(**values)
        except ValidationError as exc:  # (a TypeError for a keyword the section lacks would say less)
            raise ValueError("controller." + format_validation_error(exc).splitlines()[0]) from None
        self.period = config.period
        return config

    @classmethod
    def from_config(cls, config, model, base_dir=None):
        """The controller of a scenario's ``[controller]`` section (``cls.Config``, checked): a built-in
        law's keyword arguments are its ``Config``'s fields, by name (``base_dir``: for a section that
        names files)."""
        return cls(model, **{name: getattr(config, name) for name in type(config).model_fields if name != "kind"})

    @property
    def update_time(self):
        """The time between the law's updates (s): its period, or the sample time (set by :meth:`reset`)."""
        return self.sample_time * self.every

    def update(self, u):
        """The law at one update: ``u`` a :class:`ControlInput`; returns a :class:`ControlOutput`
        (:attr:`Output.FORCE`) or an :class:`ActuatorCommand` (:attr:`Output.ACTUATORS`)."""
        keys = _compute_keys(tuple(self.reads))
        if not keys:
            return self.compute(u.t, u.xi, u.dxi, u.ref)
        return self.compute(u.t, u.xi, u.dxi, u.ref, **{r: getattr(u, r) for r in keys})

    def compute(self, t, xi, dxi, ref):
        """Control at time ``t`` (s) for state ``xi, dxi`` (8,) and reference ``ref`` (what
        :meth:`update` calls; a law that overrides ``update`` may leave it raising).

        Parameters
        ----------
        t : float
        xi, dxi : ndarray, shape (8,)
        ref : tiltquad.model.reference.ReferenceSample

        Returns
        -------
        ControlOutput or ActuatorCommand
        """
        raise NotImplementedError(f"{type(self).__qualname__}: implement compute() or update()")


@functools.lru_cache(maxsize=256)
def _compute_keys(reads):
    """The inputs of ``reads`` that :meth:`Controller.update` hands ``compute`` as keywords, once per tuple
    (the stepped path calls it every sample)."""
    return tuple(r for r in reads if r in COMPUTE_INPUTS)


def samples_per_update(period, sample_time):
    """``period / sample_time`` as a whole number >= 1 (1 for a period of None); ValueError naming
    ``controller.period`` otherwise."""
    if period is None:
        return 1
    if isinstance(period, (bool, np.bool_)) or not isinstance(period, (int, float, np.integer, np.floating)):
        raise ValueError(f"controller.period: need a number of seconds or None, got {period!r}")
    period = float(period)
    ratio = period / sample_time if np.isfinite(period) and period > 0 else 0.0
    if not ratio < 2.0 ** 40:  # (a count of samples the loop holds as an integer)
        raise ValueError(f"controller.period: {period!r} s is more than 2^40 samples of {sample_time!r} s")
    m = int(round(ratio))
    # relative to the period, at float32's precision: a period given as float32 is still its multiple
    if m < 1 or abs(m * sample_time - period) > 1e-6 * period:
        raise ValueError(f"controller.period: {period!r} s is not a whole multiple (>= 1) of the sample time "
                         f"{sample_time!r} s")
    return m


class LawConfig(_Strict):
    """The fields of every built-in law's ``[controller]`` section, beside its own gains."""

    period: Optional[PositiveReal] = Field(
        None, description="the law's period (s): a whole multiple of the sample time, its output held between "
                          "updates; none: every sample")


class ControllerPack(NamedTuple):
    """A compiled controller as the compiled loop holds it: its law, parameters and state arrays,
    ``reads_contact`` (1: the law reads the input ``contact``, :class:`ControlInput`; 0: it is given
    zeros) and ``every``: the samples per update of the law (:attr:`Controller.period` over the sample
    time; its output held between)."""

    law: object
    params: np.ndarray
    state: np.ndarray
    reads_contact: int
    every: int


class CompiledController(Controller):
    """A controller whose law is a compiled kernel; it runs inside the compiled loop.

    The law (write it with :func:`tiltquad.core.kernel.controller_law`) is::

        law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s) -> int

    with ``t`` the sample time and ``Ts`` the time between the law's updates (s: its period, or the
    sample time); ``xi, dxi`` (8,) what the controller measures (m, rad; m/s, rad/s);
    ``x1d, dx1d, ddx1d`` (8,) the reference; ``M`` (8, 8) and ``h = V dxi + G`` (8,) of the
    controller's model at the measured state (kg, kg m, kg m^2; N, N m); ``achieved`` (8,) the
    generalized force the actuators could achieve at the previous sample, less a force loop's push
    (all of it for a law that reads ``contact``; zeros at the first); ``contact`` (8,) the contact a
    force loop balances (:class:`ControlInput`'s ``contact``; zeros unless the class declares
    ``reads = ("achieved", "contact")``); ``params`` (p,) the law's constants;
    ``state`` (m,) its own state, updated in place; outputs ``f_qm`` (8,) F_QM (N, N m) and ``s``
    (8,) a signal to log (the sliding variable, or NaN). It returns 0, or non-zero to stop the
    run as failed. Everything is in the paper's coordinate order; it must not raise.

    Parameters
    ----------
    model : tiltquad.model.dynamics.Dynamics
    law : compiled function of :data:`~tiltquad.core.kernel.CONTROLLER_SIGNATURE`
    params : array_like (p,)
    state : array_like (m,)
        The state at the start of every run (copied at :meth:`reset`).
    checked : bool
        A law that is not tiltquad's own always runs behind a guard, so that a raise stops the run
        as ``control_failed`` (the law raised) instead of passing unseen
        (:func:`tiltquad.core.kernel.guarded`); ``checked`` also compiles it with bounds checks, so that
        an index out of bounds does the same instead of corrupting memory. ``False`` drops the
        bounds checks of a law you trust (a little faster).
    """

    law = None
    #: A compiled law is always given ``achieved`` (zeros at the first sample); one that also declares
    #: ``"contact"`` is given the contact a force loop balances (:class:`ControlInput`), zeros otherwise.
    reads = ("achieved",)
    _compute_optional = ("contact",)

    def __init__(self, model, law=None, params=(), state=(), checked=True, period=None):
        super().__init__(model)
        if period is not None:
            self.period = period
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
        return ControllerPack(self.function, self.params, self.state, int("contact" in self.reads), int(self.every))

    def compute(self, t, xi, dxi, ref, achieved=None, contact=None):
        xi = contiguous(xi, (8,), "xi")
        dxi = contiguous(dxi, (8,), "dxi")
        M, h = self.model.mass_and_bias(xi, dxi)
        f_qm, s = np.empty(8), np.full(8, np.nan)
        ach = np.zeros(8) if achieved is None else contiguous(achieved, (8,), "achieved", finite=False)
        balanced = np.zeros(8) if contact is None else contiguous(contact, (8,), "contact")
        code = self.law(float(t), self.update_time, xi, dxi, contiguous(ref.x1d, (8,), "x1d"),
                        contiguous(ref.dx1d, (8,), "dx1d"), contiguous(ref.ddx1d, (8,), "ddx1d"),
                        np.ascontiguousarray(M, dtype=float), np.ascontiguousarray(h, dtype=float), ach, balanced,
                        self.params, self.state, f_qm, s)
        self.code = int(code)
        if code != 0:
            f_qm[:] = np.nan
        return ControlOutput(f_qm, s)


def per_coordinate(value):
    """A gain the section checked (a scalar or 8 values) as an array (8,), one value per coordinate."""
    return np.array(np.broadcast_to(np.asarray(value, dtype=float), (8,)))
