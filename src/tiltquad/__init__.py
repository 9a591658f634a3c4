"""tiltquad: simulation and control of tilt-rotor quadrotor manipulators.

The package root stays light: it imports neither Pinocchio nor matplotlib, and the names below
load their modules on first use::

    import tiltquad

    result = tiltquad.run_scenario("paper-tracking")       # tiltquad.assemble.run_scenario
    scenario = tiltquad.load_scenario("my-scenario.toml")  # tiltquad.config.load_scenario
    result = tiltquad.load_result("out/result.parquet")    # tiltquad.sim.load_result
"""

import importlib

__version__ = "0.1.0"

#: The names the root gives, each from the module that defines it (imported when first asked for).
_LAZY = {
    "run_scenario": "tiltquad.assemble",
    "load_scenario": "tiltquad.config",
    "simulate": "tiltquad.sim",
    "load_result": "tiltquad.sim",
    "scenarios": "tiltquad.scenarios",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        module = importlib.import_module(_LAZY[name])
        return module if module.__name__.endswith("." + name) else getattr(module, name)
    raise AttributeError(f"module 'tiltquad' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
