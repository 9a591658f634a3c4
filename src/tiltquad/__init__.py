"""tiltquad: simulation and control of tilt-rotor quadrotor manipulators.

The package root stays light: it imports neither Pinocchio nor matplotlib.
Import the pieces you need from their modules::

    from tiltquad.scenario import load_scenario
    from tiltquad.sim import simulate
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
