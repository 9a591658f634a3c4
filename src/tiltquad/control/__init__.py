"""Controllers: one module per law, all behind :class:`~tiltquad.control.base.Controller`.

The built-in laws are compiled kernels wrapped in :class:`CompiledController` subclasses; each
is one entry of ``CONTROLLERS`` (``[controller] kind = ...`` in a scenario). A user's law is a
``Controller`` subclass (Python path, ``examples/custom_controller.py``) or a compiled law
(both paths, ``examples/compiled_controller.py``).
"""

from ..core.registry import Registry
from .adrc import ADRCController
from .backstepping import BacksteppingController
from .nmpc import NMPCController
from .base import ActuatorCommand, CompiledController, ControlInput, ControlOutput, Controller, ControllerPack, Output
from .slidingmode import SlidingModeController
from .supertwisting import SuperTwistingController
from .userlaw import UserLawController

#: The controllers a scenario can name: one entry each.
CONTROLLERS = Registry("controller")
for _cls in (BacksteppingController, SuperTwistingController, SlidingModeController, ADRCController, UserLawController,
             NMPCController):
    CONTROLLERS.add(_cls)

__all__ = ["ADRCController", "ActuatorCommand", "BacksteppingController", "CONTROLLERS", "CompiledController",
           "ControlInput", "ControlOutput", "Controller", "ControllerPack", "NMPCController", "Output", "SlidingModeController", "SuperTwistingController", "UserLawController"]
