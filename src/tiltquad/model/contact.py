"""Compliant point contact at the tool: planes, a Hunt-Crossley normal force that never pulls, and
regularised Coulomb friction (one law, called by both simulation paths).

A surface is a plane through a point ``p_S`` (m, F_W) with a unit normal ``n`` pointing out of it,
into the free side. The tool tip at ``p_WE`` with velocity ``v_WE`` penetrates it by
``delta = (p_S - p_WE) . n`` when ``delta > 0``. Then (Hunt and Crossley 1975, with the linear
spring of exponent 1, as in Drake's compliant point contact)::

    f_n = max(0, k delta (1 + d ddelta/dt))        ddelta/dt = -v_WE . n
    f_t = -mu f_n v_t / sqrt(|v_t|^2 + v_s^2)      v_t = v_WE - (v_WE . n) n

and the surface pushes the tool with ``f = f_n n + f_t`` (N, F_W). ``k`` is the stiffness (N/m),
``d`` the dissipation (s/m): the damping ``k d delta`` grows with the penetration, so the force is
continuous at first touch (no jump of ``c v`` as a plain spring-damper gives) and the clamp at zero
only acts while the tool leaves faster than ``1/d``; it never pulls. ``mu`` is Coulomb's
coefficient; below the slip speed ``v_s`` (m/s) friction is viscous (slope ``mu f_n / v_s``), which
stands for sticking: a tangential push below ``mu f_n`` creeps at ``v_s F / sqrt((mu f_n)^2 - F^2)``,
one above it slides and accelerates. docs/contact.md gives the step these need.

The force enters the dynamics as ``J_E^T f`` (8,), ``J_E`` the tool tip's translational Jacobian.
"""

from typing import Annotated, NamedTuple

import numpy as np
from pydantic import Field, field_validator

from ..core.kernel import contiguous, kernel
from ..core.numbers import NonNegativeReal, PositiveReal, Vec3, unit_vector
from ..core.numbers import Strict as _Strict

#: Columns of a surfaces array (n_surfaces, 10): one table the packing, the law and the checks read.
SURFACE_COLUMNS = ("px", "py", "pz", "nx", "ny", "nz", "stiffness", "dissipation", "friction", "slip_speed")
S_POINT, S_NORMAL, S_K, S_D, S_MU, S_VS = 0, 3, 6, 7, 8, 9
N_COLUMNS = len(SURFACE_COLUMNS)


class Surface(NamedTuple):
    """A contact plane: ``point`` (3,) m and outward ``normal`` (3,) in F_W (normalised when packed),
    ``stiffness`` N/m, ``dissipation`` s/m, ``friction`` (Coulomb's mu, 1), ``slip_speed`` m/s."""

    point: tuple
    normal: tuple
    stiffness: float
    dissipation: float = 0.0
    friction: float = 0.0
    slip_speed: float = 0.01


def pack_surfaces(surfaces):
    """The surfaces as the array (n, 10) the kernels read (:data:`SURFACE_COLUMNS`); ValueError naming
    ``contact.surfaces.i.field`` for a bad value."""
    rows = []
    for i, s in enumerate(surfaces):
        point = contiguous(s.point, (3,), f"contact.surfaces.{i}.point")
        try:
            normal = unit_vector(contiguous(s.normal, (3,), f"contact.surfaces.{i}.normal"))
        except ValueError as exc:
            raise ValueError(f"contact.surfaces.{i}.normal: {exc}") from None
        for name, positive in (("stiffness", True), ("dissipation", False), ("friction", False), ("slip_speed", True)):
            value = float(getattr(s, name))
            if not (np.isfinite(value) and (value > 0 if positive else value >= 0)):
                raise ValueError(f"contact.surfaces.{i}.{name}: must be finite and {'> 0' if positive else '>= 0'}, "
                                 f"got {value}")
        rows.append([*point, *normal, s.stiffness, s.dissipation, s.friction, s.slip_speed])
    return np.ascontiguousarray(np.array(rows, dtype=float).reshape(len(rows), N_COLUMNS))


#: No surfaces: what a run without contact packs (the kernels then do nothing).
NO_SURFACES = np.zeros((0, N_COLUMNS))


@kernel(inline=True)
def contact_force_into(surfaces, p, v, f):
    """The force (N, F_W) the surfaces (n, 10) exert on the tool tip at ``p`` (3,) m moving at ``v`` (3,)
    m/s, summed over the planes it penetrates, into ``f`` (3,); returns the number of planes touched."""
    f[0], f[1], f[2] = 0.0, 0.0, 0.0
    touching = 0
    for i in range(surfaces.shape[0]):
        nx, ny, nz = surfaces[i, S_NORMAL], surfaces[i, S_NORMAL + 1], surfaces[i, S_NORMAL + 2]
        depth = ((surfaces[i, S_POINT] - p[0]) * nx + (surfaces[i, S_POINT + 1] - p[1]) * ny
                 + (surfaces[i, S_POINT + 2] - p[2]) * nz)
        if depth <= 0.0:
            continue
        vn = v[0] * nx + v[1] * ny + v[2] * nz
        fn = surfaces[i, S_K] * depth * (1.0 - surfaces[i, S_D] * vn)
        if fn <= 0.0:  # leaving faster than 1 / dissipation: the surface does not pull
            continue
        touching += 1
        tx, ty, tz = v[0] - vn * nx, v[1] - vn * ny, v[2] - vn * nz
        vs = surfaces[i, S_VS]
        scale = surfaces[i, S_MU] * fn / np.sqrt(tx * tx + ty * ty + tz * tz + vs * vs)
        f[0] += fn * nx - scale * tx
        f[1] += fn * ny - scale * ty
        f[2] += fn * nz - scale * tz
    return touching


@kernel(inline=True)
def surface_crossed(surfaces, p):
    """The first surface (index + 1) that the point ``p`` (3,) m is behind, or 0: for the parts of the
    vehicle that do not touch (the body, the rotors, the elbow), whose crossing is a crash."""
    for i in range(surfaces.shape[0]):
        depth = ((surfaces[i, S_POINT] - p[0]) * surfaces[i, S_NORMAL]
                 + (surfaces[i, S_POINT + 1] - p[1]) * surfaces[i, S_NORMAL + 1]
                 + (surfaces[i, S_POINT + 2] - p[2]) * surfaces[i, S_NORMAL + 2])
        if depth > 0.0:
            return i + 1
    return 0


def contact_force(surfaces, p, v):
    """:func:`contact_force_into` from Python: the force (3,) N on a tool tip at ``p`` moving at ``v``."""
    f = np.zeros(3)
    contact_force_into(contiguous(surfaces, (-1, N_COLUMNS), "contact.surfaces"), contiguous(p, (3,), "p"),
                       contiguous(v, (3,), "v"), f)
    return f


def stability_polynomial(tableau, z):
    """``R(z) = 1 + z b^T (I - z A)^-1 1`` of an explicit Runge-Kutta tableau at complex ``z``: a step of
    ``y' = lambda y`` multiplies ``y`` by ``R(h lambda)``; the step is stable where ``|R| <= 1``."""
    A = np.asarray(tableau.a, dtype=float) / np.asarray(tableau.a_den, dtype=float).reshape(-1, 1)
    b = np.asarray(tableau.b, dtype=float) / float(tableau.b_den)
    s = b.shape[0]
    A = A[:s, :s]
    return 1.0 + z * b @ np.linalg.solve(np.eye(s) - z * A, np.ones(s))


#: The margin a contact's fastest mode keeps inside the step's stability region: ``|R(h lambda / SAFETY)|``
#: must stay <= 1, so that the configurations a run passes through (other effective masses) and the
#: force levels it reaches keep it stable, and the contact transients are resolved, not only bounded.
STEP_SAFETY = 2.0


def contact_modes(surface, m_eff, f_normal):
    """The eigenvalues (1/s) of the tool tip of effective mass ``m_eff`` (kg) resting on ``surface``
    with a normal force ``f_normal`` (N): the normal spring-damper ``m s^2 + d f_n s + k`` (the
    Hunt-Crossley damping at that load is ``d f_n``) and the friction's viscous slope
    ``-mu f_n / (v_s m)``."""
    k, d, mu, vs = surface[S_K], surface[S_D], surface[S_MU], surface[S_VS]
    c = d * f_normal
    normal = np.roots([m_eff, c, k]).astype(complex)
    modes = list(normal)
    if mu > 0:
        modes.append(complex(-mu * f_normal / (vs * m_eff)))
    return modes


def step_stable(tableau, h, surface, m_eff, f_normal):
    """Whether a fixed step ``h`` (s) of ``tableau`` integrates :func:`contact_modes` with the margin
    :data:`STEP_SAFETY`."""
    return all(abs(stability_polynomial(tableau, h * lam * STEP_SAFETY)) <= 1.0 + 1e-12
               for lam in contact_modes(surface, m_eff, f_normal))


def substeps_needed(tableau, sample_time, surface, m_eff, f_normal, most=1000):
    """The fewest plant steps per sample that integrate the contact stably (:func:`step_stable`), or None
    if even ``most`` do not."""
    for n in range(1, most + 1):
        if step_stable(tableau, sample_time / n, surface, m_eff, f_normal):
            return n
    return None


#: The normal force the step check assumes, in vehicle weights (the friction's slope, and the
#: Hunt-Crossley damping, grow with it): twice the vehicle's weight.
CHECK_FORCE_WEIGHTS = 2.0


def effective_mass(robot, xi):
    """The tool tip's smallest effective mass (kg) at ``xi`` (8,): ``1 / lambda_max(J_E M^-1 J_E^T)``, the
    mass a force at the tip meets along its most yielding direction (the arm's joints free)."""
    from .dynamics import Dynamics

    dyn = Dynamics(robot)
    xi = np.asarray(xi, dtype=float)
    _, J = dyn.tool_jacobian(xi)
    mobility = J @ np.linalg.solve(dyn.mass_matrix(xi), J.T)
    return float(1.0 / np.max(np.linalg.eigvalsh(0.5 * (mobility + mobility.T))))


# --- the scenario's sections: [contact] and its [[contact.surfaces]] ----------------------------


#: Bounds of a surface's numbers: stiffer than steel on steel (1e9 N/m needs a plant step of nanoseconds),
#: a dissipation that stops the tool in well under a millimetre, a friction coefficient no material has.
MAX_STIFFNESS, MAX_DISSIPATION, MAX_FRICTION = 1e9, 1e3, 10.0


class SurfaceConfig(_Strict):
    """A contact plane (:mod:`tiltquad.model.contact`): a ``point`` on it (m, F_W), its outward ``normal`` (F_W,
    normalised; the tool is on that side), ``stiffness`` (N/m), Hunt-Crossley ``dissipation`` (s/m)
    and Coulomb ``friction`` (mu, 1)."""

    point: Vec3
    normal: Vec3
    stiffness: Annotated[PositiveReal, Field(le=MAX_STIFFNESS)]
    dissipation: Annotated[NonNegativeReal, Field(le=MAX_DISSIPATION)] = 0.0
    friction: Annotated[NonNegativeReal, Field(le=MAX_FRICTION)] = 0.0

    @field_validator("normal")
    @classmethod
    def _normal(cls, value):
        unit_vector(value)  # a direction of any size; zero refused
        return value


class ContactConfig(_Strict):
    """What the tool tip touches: ``[[contact.surfaces]]`` planes, and the speed (m/s) below which
    friction is viscous (it stands for sticking; docs/contact.md)."""

    surfaces: tuple[SurfaceConfig, ...] = ()
    slip_speed: PositiveReal = 0.01

    def records(self):
        """The surfaces as :class:`tiltquad.model.contact.Surface` records (what a plant takes)."""
        return [Surface(s.point, s.normal, s.stiffness, s.dissipation, s.friction, self.slip_speed)
                for s in self.surfaces]

    def packed(self):
        """The surfaces as :func:`tiltquad.model.contact.pack_surfaces` packs them (s, 10)."""
        return pack_surfaces(self.records())
