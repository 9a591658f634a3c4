"""Actuation: rotor geometry and wrench, the actuator model, and the allocations.

``ALLOCATIONS`` is the registry of allocation methods (``[allocation] method`` in a scenario).
"""

from ..core.registry import Registry
from .actuators import ActuatorLimits, ActuatorModel
from .allocation import AllocationPack, Allocator, CompiledAllocation, PseudoInverse
from .constrained import ConstrainedAllocation
from .exact import ExactAllocation
from .rotors import Actuation, allocation_matrix, rotor_wrench_into

#: The allocation methods a scenario can name: one entry each.
ALLOCATIONS = Registry("allocation", field="method")
ALLOCATIONS.add(PseudoInverse)
ALLOCATIONS.add(ConstrainedAllocation)
ALLOCATIONS.add(ExactAllocation)

__all__ = ["ALLOCATIONS", "AllocationPack", "ConstrainedAllocation", "Actuation", "ActuatorLimits", "ActuatorModel", "Allocator", "CompiledAllocation",
           "ExactAllocation", "PseudoInverse", "allocation_matrix", "rotor_wrench_into"]
