"""Controllers: one module per law, all behind :class:`~tiltquad.control.base.Controller`.

The built-in laws are importable from here; a user's law is a subclass of
``Controller`` (see ``examples/custom_controller.py``).
"""

from .backstepping import BacksteppingController
from .base import ControlOutput, Controller
from .slidingmode import SlidingModeController
from .supertwisting import SuperTwistingController

__all__ = ["BacksteppingController", "ControlOutput", "Controller", "SlidingModeController", "SuperTwistingController"]
