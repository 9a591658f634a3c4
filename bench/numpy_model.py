"""The robot's dynamics written the way most people would: numpy arrays, one body at a time.

For the solve_ivp baseline of bench_fast.py (issue 3 defines it with a numpy
model). Per body: position and rotation from the Euler angles and the arm
angles, its velocity Jacobians, then ``M = sum(m Jv^T Jv + Jw^T I Jw)`` and
``h = sum(Jv^T m (dJv dxi - g) + Jw^T (I dJw dxi + w x I w))``, with the
Jacobian rates ``dJ dxi`` from the bias accelerations. Paper order
``[x, y, z, phi, theta, psi, q1, q2]``; tests/test_bench.py checks it
against Pinocchio.
"""

import numpy as np

from tiltquad.core.rotations import euler_to_matrix, rot_z


def _rz(q):
    return rot_z(q)


def _cross(a, b):
    """a x b of 3-vectors (numpy's np.cross costs ~10 us a call for 3-vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class NumpyDynamics:
    """M, h and forward dynamics of a :class:`~tiltquad.model.robot.Robot` in plain numpy (paper order)."""

    def __init__(self, robot):
        arm = robot.arm
        self.m = np.array([robot.body.mass, arm.link1.mass, arm.link2.mass])
        self.I = [np.diag(robot.body.inertia), np.diag(arm.link1.inertia), np.diag(arm.link2.inertia)]
        self.R_B0 = np.asarray(arm.R_B0, float)
        self.p_B0 = np.asarray(arm.base_position, float)
        self.l1 = arm.link1.length
        self.c1 = np.array([arm.link1.com_fraction * arm.link1.length, 0.0, 0.0])
        self.c2 = np.array([arm.link2.com_fraction * arm.link2.length, 0.0, 0.0])
        self.g = np.array([0.0, 0.0, robot.gravity])

    def _bodies(self, xi, dxi):
        """Per body: rotation, com position, Jv (3, 8), Jw (3, 8), bias accelerations (com, angular)."""
        phi, theta, psi = xi[3:6]
        R = euler_to_matrix(xi[3:6])
        a_psi = np.array([0.0, 0.0, 1.0])
        a_th = np.array([-np.sin(psi), np.cos(psi), 0.0])
        a_ph = R[:, 0]
        R6 = R @ self.R_B0 @ _rz(xi[6])
        R7 = R6 @ _rz(xi[7])
        a6 = R @ self.R_B0[:, 2]
        r0 = R @ self.p_B0
        r1 = r0 + R6 @ np.array([self.l1, 0.0, 0.0])
        coms = [np.zeros(3), r0 + R6 @ self.c1, r1 + R7 @ self.c2]
        # angular velocity Jacobians (columns: x y z phi theta psi q1 q2)
        Jw_b = np.zeros((3, 8))
        Jw_b[:, 3], Jw_b[:, 4], Jw_b[:, 5] = a_ph, a_th, a_psi
        Jw_1 = Jw_b.copy()
        Jw_1[:, 6] = a6
        Jw_2 = Jw_1.copy()
        Jw_2[:, 7] = a6
        Jw = [Jw_b, Jw_1, Jw_2]
        joints = [(3, np.zeros(3)), (4, np.zeros(3)), (5, np.zeros(3)), (6, r0), (7, r1)]
        Jv = []
        for b, c in enumerate(coms):
            J = np.zeros((3, 8))
            J[:, 0:3] = np.eye(3)
            for j, origin in joints[: 3 + b]:
                J[:, j] = _cross(Jw[2][:, j], c - origin)
            Jv.append(J)
        # bias accelerations: angular, then points
        w = [Jw_b @ dxi, Jw_1 @ dxi, Jw_2 @ dxi]
        al_b = dxi[5] * dxi[4] * _cross(a_psi, a_th) + dxi[3] * _cross(w[0], a_ph)
        al_1 = al_b + dxi[6] * _cross(w[0], a6)
        al_2 = al_1 + dxi[7] * _cross(w[1], a6)
        al = [al_b, al_1, al_2]

        def point(alpha, om, r):
            return _cross(alpha, r) + _cross(om, _cross(om, r))

        acc0 = point(al_b, w[0], r0)
        acc1 = acc0 + point(al_1, w[1], r1 - r0)
        acc = [point(al_b, w[0], coms[0]), acc0 + point(al_1, w[1], coms[1] - r0),
               acc1 + point(al_2, w[2], coms[2] - r1)]
        Rs = [R, R6, R7]
        return Rs, Jv, Jw, w, al, acc

    def mass_and_bias(self, xi, dxi):
        """``(M (8, 8), h (8,))``: mass matrix and ``V dxi + G``."""
        Rs, Jv, Jw, w, al, acc = self._bodies(xi, dxi)
        M = np.zeros((8, 8))
        h = np.zeros(8)
        for b in range(3):
            Iw = Rs[b] @ self.I[b] @ Rs[b].T
            M += self.m[b] * Jv[b].T @ Jv[b] + Jw[b].T @ Iw @ Jw[b]
            h += Jv[b].T @ (self.m[b] * (acc[b] - self.g)) + Jw[b].T @ (Iw @ al[b] + _cross(w[b], Iw @ w[b]))
        return M, h

    def forward(self, xi, dxi, force):
        """Generalized accelerations ``M^-1 (force - h)`` (8,)."""
        M, h = self.mass_and_bias(xi, dxi)
        return np.linalg.solve(M, force - h)
