"""tiltquad: simulation and control of tilt-rotor quadrotor manipulators.

The package root stays light: it imports neither Pinocchio nor matplotlib, and the names below
load their modules on first use::

    import tiltquad

    result = tiltquad.run_scenario("paper-tracking")       # tiltquad.scenarios.assemble.run_scenario
    scenario = tiltquad.load_scenario("my-scenario.toml")  # tiltquad.scenarios.load
    result = tiltquad.load_result("out/result.parquet")    # tiltquad.sim.load_result
"""

import importlib

__version__ = "0.1.0"

#: The names the root gives: each the module that defines it and its name there (imported when first asked for).
_LAZY = {
    "run_scenario": ("tiltquad.scenarios.assemble", "run_scenario"),
    "load_scenario": ("tiltquad.scenarios", "load"),
    "simulate": ("tiltquad.sim", "simulate"),
    "load_result": ("tiltquad.sim", "load_result"),
    "scenarios": ("tiltquad.scenarios", None),
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        module_name, attribute = _LAZY[name]
        module = importlib.import_module(module_name)
        return module if attribute is None else getattr(module, attribute)
    raise AttributeError(f"module 'tiltquad' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
