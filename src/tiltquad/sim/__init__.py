"""Closed-loop simulation: digital controller with zero-order hold, fixed-step plant integration."""

from ..model.sensing import Sensor
from .loop import simulate
from .plant import Plant
from .result import SIGNALS, SimResult, load_result

__all__ = ["Plant", "SIGNALS", "Sensor", "SimResult", "load_result", "simulate"]
