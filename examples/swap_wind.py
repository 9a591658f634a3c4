"""Take a scenario apart and change one piece: contact-push with a wind model of your own, in Python.

``build`` gives the scenario's parts (plant robot, wind, payload, ground, contact surfaces, controller,
reference, allocation, sensor, force loop, timing); ``dataclasses.replace`` swaps one and keeps the
rest: here the wind, while the wall, the force loop and the force sensor stay the scenario's.
The compiled loop calls the Python wind back at every integrator stage (tiltquad.core.bridge): the run
stays on the compiled path. Both runs are cut to 4 s, under a second after the tool touches the wall (at
about 3.2 s): the shipped push is still rising to its 5 N there.
Run: python examples/swap_wind.py
"""

import dataclasses

import numpy as np

from tiltquad.scenarios.assemble import build
from tiltquad.wind import WindModel


class Breeze(WindModel):
    """A steady push along the wall's normal, ``mean`` N, with a slow swell of ``swell`` N at 0.5 Hz."""

    def __init__(self, mean=1.0, swell=0.5):
        self.mean, self.swell = mean, swell

    def force(self, t, xi, dxi):
        return np.array([self.mean + self.swell * np.sin(np.pi * t), 0.0, 0.0])


parts = build("contact-push")
windy = dataclasses.replace(parts, wind=Breeze(), duration=4.0)
for name, p in (("as shipped", dataclasses.replace(parts, duration=4.0)), ("with a breeze", windy)):
    res = p.simulate()
    late = res.t >= 3.0
    f_n = -res.f_contact[late, 0]  # the wall pushes back along -x
    print(f"{name:14s}: {res.status} on the {res.meta['backend']} path, wind {type(p.wind).__name__}, "
          f"sensor noise {p.sensor.noise_force if p.sensor else 0} N, force loop {res.meta['force_control']}, "
          f"{len(p.surfaces)} surface(s); normal force over the last second {f_n.mean():.2f} N "
          f"(set-point {p.force_control.config.setpoint:g} N)")
