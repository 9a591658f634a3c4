"""Wind models: the external force ``F_wind`` (N, in F_W) on the translational coordinates (Eq. 12).

One module per built-in wind (its kernel, its class, its config); ``WINDS`` registers them
(``[wind] kind = ...`` in a scenario). A new Python wind subclasses :class:`WindModel`; a new
compiled one subclasses :class:`CompiledWind` (see ``examples/custom_wind.py``).
"""

from ..core.registry import Registry
from .base import CompiledWind, NoWind, WindModel, WindPack
from .constant import ConstantWind
from .dryden import DrydenWind
from .gust import OneMinusCosineGust
from .sinusoid import SinusoidalWind
from .tabulated import TabulatedWind

#: The winds a scenario can name: one entry each.
WINDS = Registry("wind")
for _cls in (NoWind, SinusoidalWind, ConstantWind, OneMinusCosineGust, TabulatedWind, DrydenWind):
    WINDS.add(_cls)

__all__ = ["CompiledWind", "ConstantWind", "DrydenWind", "NoWind", "OneMinusCosineGust", "SinusoidalWind",
           "TabulatedWind", "WINDS", "WindModel", "WindPack"]
