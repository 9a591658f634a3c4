"""Rigid-body dynamics of the compiled loop, specialised to the aerial manipulator's structure (Numba).

:mod:`tiltquad.model.chain.model` treats the robot as a general chain of eight
joints (for the IK). Every :class:`~tiltquad.model.robot.Robot` has the same structure, though:
three prismatic joints along the world axes and three Euler joints
(``psi`` about z_W, ``theta`` about the turned y, ``phi`` about x_B), all
through the body origin ``p``, carrying the body; then two revolute arm
joints about their own z axes. The kernels here use that structure
(spatial quantities about ``p``, composite inertias of three bodies, body
wrenches for the bias, block elimination of the translational block
``M_tt = m I`` in the solve): about 0.3 us for M, h and the accelerations, a third
of general world-frame spatial algebra over the eight joints (measured in this repository's history).
Any parameters read from a file still run here: they are packed from the
:class:`~tiltquad.model.chain.model.ChainModel` into one flat array
(:func:`pack_params`), which checks that the chain has this structure.
Pinocchio is the oracle the tests compare these with.

Chain order throughout: ``q = [x, y, z, psi, theta, phi, q1, q2]``.
Vectors are 3-tuples and matrices tuples of three rows, so the kernels
keep them in registers.
"""

import numpy as np
from numba import njit

from ...core.rotations import euler_matrix, euler_of

# offsets into the parameter array of pack_params
_MB, _CB, _IB = 0, 1, 4            # body: mass (kg), com in F_B (m), inertia about com in F_B (kg m^2)
_R6, _T6 = 13, 22                  # joint 6 placement in F_B (R_B0, base position)
_R7, _T7 = 25, 34                  # joint 7 placement in joint 6's frame
_M1, _C1, _I1 = 37, 38, 41         # link 1 in joint 6's frame
_M2, _C2, _I2 = 50, 51, 54         # link 2 in joint 7's frame
_G, _RT, _TT = 63, 66, 75          # gravity (m/s^2) in F_W; tool frame in joint 7's frame
N_PARAMS = 78


def pack_params(chain):
    """The flat parameter array (78,) of a :class:`~tiltquad.model.chain.model.ChainModel` of a robot.

    Raises
    ------
    ValueError
        If the chain does not have the aerial manipulator's structure (joint types and
        axes, base joints at the body origin, massless base joints).
    """
    e = np.eye(3)
    jt = np.asarray(chain.jtype)
    axes = np.asarray(chain.axis)
    expected = np.array([e[0], e[1], e[2], e[2], e[1], e[0], e[2], e[2]])
    if (list(jt) != [0, 0, 0, 1, 1, 1, 1, 1] or not np.array_equal(axes, expected)
            or not np.allclose(chain.R_pl[:6], np.eye(3), rtol=0, atol=0)
            or np.any(chain.t_pl[:6] != 0.0) or np.any(chain.mass[:5] != 0.0)):
        raise ValueError("chain: not the aerial manipulator's structure (x, y, z, psi, theta, phi, q1, q2 "
                         "with massless base joints at the body origin), which these kernels assume")
    par = np.zeros(N_PARAMS)
    par[_MB] = chain.mass[5]
    par[_CB:_CB + 3] = chain.com[5]
    par[_IB:_IB + 9] = np.ravel(chain.inertia[5])
    par[_R6:_R6 + 9] = np.ravel(chain.R_pl[6])
    par[_T6:_T6 + 3] = chain.t_pl[6]
    par[_R7:_R7 + 9] = np.ravel(chain.R_pl[7])
    par[_T7:_T7 + 3] = chain.t_pl[7]
    par[_M1] = chain.mass[6]
    par[_C1:_C1 + 3] = chain.com[6]
    par[_I1:_I1 + 9] = np.ravel(chain.inertia[6])
    par[_M2] = chain.mass[7]
    par[_C2:_C2 + 3] = chain.com[7]
    par[_I2:_I2 + 9] = np.ravel(chain.inertia[7])
    par[_G:_G + 3] = chain.gravity
    par[_RT:_RT + 9] = np.ravel(chain.R_tool)
    par[_TT:_TT + 3] = chain.t_tool
    return par


# --- 3-vectors and 3x3 matrices as tuples -------------------------------------------------------

@njit(cache=True, error_model="numpy", inline="always")
def _v(a, i):
    return (a[i], a[i + 1], a[i + 2])


@njit(cache=True, error_model="numpy", inline="always")
def _m(a, i):
    return ((a[i], a[i + 1], a[i + 2]), (a[i + 3], a[i + 4], a[i + 5]), (a[i + 6], a[i + 7], a[i + 8]))


@njit(cache=True, error_model="numpy", inline="always")
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, error_model="numpy", inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, error_model="numpy", inline="always")
def _mul(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, error_model="numpy", inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy", inline="always")
def _mv(A, v):
    return (_dot(A[0], v), _dot(A[1], v), _dot(A[2], v))


@njit(cache=True, error_model="numpy", inline="always")
def _col(A, k):
    return (A[0][k], A[1][k], A[2][k])


@njit(cache=True, error_model="numpy", inline="always")
def _mm(A, B):
    c0, c1, c2 = _col(B, 0), _col(B, 1), _col(B, 2)
    return ((_dot(A[0], c0), _dot(A[0], c1), _dot(A[0], c2)),
            (_dot(A[1], c0), _dot(A[1], c1), _dot(A[1], c2)),
            (_dot(A[2], c0), _dot(A[2], c1), _dot(A[2], c2)))


@njit(cache=True, error_model="numpy", inline="always")
def _turn_z(A, q):
    """A Rz(q): the first two columns of A turned by q about its third."""
    c, s = np.cos(q), np.sin(q)
    return ((c * A[0][0] + s * A[0][1], -s * A[0][0] + c * A[0][1], A[0][2]),
            (c * A[1][0] + s * A[1][1], -s * A[1][0] + c * A[1][1], A[1][2]),
            (c * A[2][0] + s * A[2][1], -s * A[2][0] + c * A[2][1], A[2][2]))


@njit(cache=True, error_model="numpy", inline="always")
def _congruence(R, I):
    """R I R^T (rows of a symmetric 3x3)."""
    RI = _mm(R, I)
    return ((_dot(RI[0], R[0]), _dot(RI[0], R[1]), _dot(RI[0], R[2])),
            (_dot(RI[1], R[0]), _dot(RI[1], R[1]), _dot(RI[1], R[2])),
            (_dot(RI[2], R[0]), _dot(RI[2], R[1]), _dot(RI[2], R[2])))


@njit(cache=True, error_model="numpy", inline="always")
def _about_point(Iw, m, c):
    """Rotational inertia about a point at offset -c from the centre of mass: Iw + m (|c|^2 1 - c c^T)."""
    cc = _dot(c, c)
    return ((Iw[0][0] + m * (cc - c[0] * c[0]), Iw[0][1] - m * c[0] * c[1], Iw[0][2] - m * c[0] * c[2]),
            (Iw[1][0] - m * c[1] * c[0], Iw[1][1] + m * (cc - c[1] * c[1]), Iw[1][2] - m * c[1] * c[2]),
            (Iw[2][0] - m * c[2] * c[0], Iw[2][1] - m * c[2] * c[1], Iw[2][2] + m * (cc - c[2] * c[2])))


@njit(cache=True, error_model="numpy", inline="always")
def _madd(A, B):
    return (_add(A[0], B[0]), _add(A[1], B[1]), _add(A[2], B[2]))


@njit(cache=True, error_model="numpy", inline="always")
def _bias_acc(alpha, w, r):
    """Acceleration of a point at offset r on a body turning at w with angular acceleration alpha."""
    return _add(_cross(alpha, r), _cross(w, _cross(w, r)))


# --- the kernels ---------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy", inline="always")
def _frames(par, q, o):
    """``(R_WB, a4, a6, R6, r0, a7, R7, r1)``: the body's rotation, the theta axis, each arm joint's axis,
    its link's rotation and its origin from ``p``, all in F_W (R_WB = Rz(psi) Ry(theta) Rx(phi))."""
    R = euler_matrix(q[o + 5], q[o + 4], q[o + 3])
    a4 = (-np.sin(q[o + 3]), np.cos(q[o + 3]), 0.0)
    Rb6 = _mm(R, _m(par, _R6))
    R6 = _turn_z(Rb6, q[o + 6])
    r0 = _mv(R, _v(par, _T6))
    Rb7 = _mm(R6, _m(par, _R7))
    R7 = _turn_z(Rb7, q[o + 7])
    r1 = _add(r0, _mv(R6, _v(par, _T7)))
    return R, a4, _col(Rb6, 2), R6, r0, _col(Rb7, 2), R7, r1


@njit(cache=True, error_model="numpy", inline="always")
def _store_frames(q, o, R, a4, R7, r1, fr):
    for i in range(3):
        fr[FR_R_WB + i, 0], fr[FR_R_WB + i, 1], fr[FR_R_WB + i, 2] = R[i][0], R[i][1], R[i][2]
        fr[FR_R_W7 + i, 0], fr[FR_R_W7 + i, 1], fr[FR_R_W7 + i, 2] = R7[i][0], R7[i][1], R7[i][2]
        fr[FR_P_W7, i] = q[o + i] + r1[i]
        fr[FR_THETA_AXIS, i] = a4[i]


#: Rows of the frames array ``fr`` (8, 3) that :func:`terms_into` fills.
FR_R_WB, FR_R_W7, FR_P_W7, FR_THETA_AXIS = 0, 3, 6, 7


@njit(cache=True, error_model="numpy", inline="always")
def body_rotation(fr):
    """``R_WB`` (row tuples) from a frames array."""
    i = FR_R_WB
    return ((fr[i, 0], fr[i, 1], fr[i, 2]), (fr[i + 1, 0], fr[i + 1, 1], fr[i + 1, 2]),
            (fr[i + 2, 0], fr[i + 2, 1], fr[i + 2, 2]))


@njit(cache=True, error_model="numpy", inline="always")
def theta_axis(fr):
    """The theta joint's axis in F_W, ``(-sin psi, cos psi, 0)``, from a frames array."""
    return fr[FR_THETA_AXIS, 0], fr[FR_THETA_AXIS, 1], fr[FR_THETA_AXIS, 2]


@njit(cache=True, error_model="numpy")
def frames_into(par, q, fr):
    """The frames of :func:`terms_into` alone (for the tool pose), into ``fr`` (8, 3)."""
    R, a4, a6, R6, r0, a7, R7, r1 = _frames(par, q, 0)
    _store_frames(q, 0, R, a4, R7, r1, fr)


@njit(cache=True, error_model="numpy")
def terms_into(par, q, qd, M, h, fr):
    """M (8, 8), h = V qd + G (8,) and frames at ``q, qd`` (8,), chain order.

    ``fr`` (8, 3) receives ``R_WB`` (rows 0-2), the rotation of joint 7's frame
    (rows 3-5), its origin in F_W (row 6) and the theta axis in F_W (row 7).
    """
    terms_at(par, q, 0, qd, 0, M, h, fr)


@njit(cache=True, error_model="numpy")
def terms_at(par, q, qo, qd, qdo, M, h, fr):
    """:func:`terms_into` with ``q`` and ``qd`` read from ``q[qo:qo + 8]`` and ``qd[qdo:qdo + 8]``
    (the compiled loop's state vector, without making views of it)."""
    R, a4, a6, R6, r0, a7, R7, r1 = _frames(par, q, qo)
    a3 = (0.0, 0.0, 1.0)
    a5 = _col(R, 0)
    # bodies: mass, centre of mass from p, inertia about it in F_W
    mb, m1, m2 = par[_MB], par[_M1], par[_M2]
    cb = _mv(R, _v(par, _CB))
    c1 = _add(r0, _mv(R6, _v(par, _C1)))
    c2 = _add(r1, _mv(R7, _v(par, _C2)))
    Ib = _congruence(R, _m(par, _IB))
    I1 = _congruence(R6, _m(par, _I1))
    I2 = _congruence(R7, _m(par, _I2))
    # composite inertias about p: mass, first moment, rotational inertia
    m7, k7, J7 = m2, _mul(m2, c2), _about_point(I2, m2, c2)
    m6, k6, J6 = m7 + m1, _add(k7, _mul(m1, c1)), _madd(J7, _about_point(I1, m1, c1))
    mt, kt, Jt = m6 + mb, _add(k6, _mul(mb, cb)), _madd(J6, _about_point(Ib, mb, cb))
    # F_j = C_j S_j = [n; f]: n = J w + k x v, f = m v + w x k
    n3, f3 = _mv(Jt, a3), _cross(a3, kt)
    n4, f4 = _mv(Jt, a4), _cross(a4, kt)
    n5, f5 = _mv(Jt, a5), _cross(a5, kt)
    v6 = _cross(r0, a6)
    v7 = _cross(r1, a7)
    n6, f6 = _add(_mv(J6, a6), _cross(k6, v6)), _add(_mul(m6, v6), _cross(a6, k6))
    n7, f7 = _add(_mv(J7, a7), _cross(k7, v7)), _add(_mul(m7, v7), _cross(a7, k7))
    for i in range(3):
        for j in range(3):
            M[i, j] = 0.0
        M[i, i] = mt
        M[i, 3], M[i, 4], M[i, 5], M[i, 6], M[i, 7] = f3[i], f4[i], f5[i], f6[i], f7[i]
    M[3, 3], M[3, 4], M[3, 5], M[3, 6], M[3, 7] = _dot(a3, n3), _dot(a3, n4), _dot(a3, n5), _dot(a3, n6), _dot(a3, n7)
    M[4, 4], M[4, 5], M[4, 6], M[4, 7] = _dot(a4, n4), _dot(a4, n5), _dot(a4, n6), _dot(a4, n7)
    M[5, 5], M[5, 6], M[5, 7] = _dot(a5, n5), _dot(a5, n6), _dot(a5, n7)
    M[6, 6], M[6, 7] = _dot(a6, n6) + _dot(v6, f6), _dot(a6, n7) + _dot(v6, f7)
    M[7, 7] = _dot(a7, n7) + _dot(v7, f7)
    for i in range(8):
        for j in range(i):
            M[i, j] = M[j, i]
    # bias: body wrenches at q'' = 0, with gravity as a base acceleration of -g
    wb = _add(_add(_mul(qd[qdo + 3], a3), _mul(qd[qdo + 4], a4)), _mul(qd[qdo + 5], a5))
    w1 = _add(wb, _mul(qd[qdo + 6], a6))
    w2 = _add(w1, _mul(qd[qdo + 7], a7))
    ab = _add(_mul(qd[qdo + 3] * qd[qdo + 4], _cross(a3, a4)), _mul(qd[qdo + 5], _cross(wb, a5)))
    al1 = _add(ab, _mul(qd[qdo + 6], _cross(wb, a6)))
    al2 = _add(al1, _mul(qd[qdo + 7], _cross(w1, a7)))
    g = _v(par, _G)
    acc0 = _sub(_bias_acc(ab, wb, r0), g)        # joint 6's origin, gravity included
    acc1 = _add(acc0, _bias_acc(al1, w1, _sub(r1, r0)))
    fb = _mul(mb, _sub(_bias_acc(ab, wb, cb), g))
    f1 = _mul(m1, _add(acc0, _bias_acc(al1, w1, _sub(c1, r0))))
    f2 = _mul(m2, _add(acc1, _bias_acc(al2, w2, _sub(c2, r1))))
    nb = _add(_mv(Ib, ab), _cross(wb, _mv(Ib, wb)))
    nn1 = _add(_mv(I1, al1), _cross(w1, _mv(I1, w1)))
    nn2 = _add(_mv(I2, al2), _cross(w2, _mv(I2, w2)))
    N7 = _add(nn2, _cross(_sub(c2, r1), f2))       # about joint 7's origin
    N6 = _add(_add(N7, _cross(_sub(r1, r0), f2)), _add(nn1, _cross(_sub(c1, r0), f1)))  # about joint 6's
    Np = _add(_add(N6, _cross(r0, _add(f1, f2))), _add(nb, _cross(cb, fb)))              # about p
    ft = _add(_add(fb, f1), f2)
    h[0], h[1], h[2] = ft[0], ft[1], ft[2]
    h[3], h[4], h[5] = _dot(a3, Np), _dot(a4, Np), _dot(a5, Np)
    h[6], h[7] = _dot(a6, N6), _dot(a7, N7)
    _store_frames(q, qo, R, a4, R7, r1, fr)


@njit(cache=True, error_model="numpy")
def solve_into(M, b, K, x):
    """Solve ``M x = b`` (8,) using ``M[0:3, 0:3] = m I``: Cholesky of the 5x5 Schur complement ``K``."""
    m = M[0, 0]
    inv_m = 1.0 / m
    # K = D - B^T B / m and the reduced right-hand side (kept in x[3:8] for now)
    for i in range(5):
        for j in range(i + 1):
            K[i, j] = M[3 + i, 3 + j] - inv_m * (M[0, 3 + i] * M[0, 3 + j] + M[1, 3 + i] * M[1, 3 + j]
                                                 + M[2, 3 + i] * M[2, 3 + j])
        x[3 + i] = b[3 + i] - inv_m * (M[0, 3 + i] * b[0] + M[1, 3 + i] * b[1] + M[2, 3 + i] * b[2])
    # Cholesky in place (lower triangle; the diagonal keeps the reciprocals) and the two sweeps.
    # Written out for the fixed size 5 rather than calling linalg.cholesky_solve_into, whose loop
    # bounds come from the array's shape: with constant bounds the compiler unrolls the solve.
    for i in range(5):
        for j in range(i + 1):
            s = K[i, j]
            for k in range(j):
                s -= K[i, k] * K[j, k]
            if i == j:
                K[i, i] = 1.0 / np.sqrt(s)
            else:
                K[i, j] = s * K[j, j]
    for i in range(5):
        s = x[3 + i]
        for k in range(i):
            s -= K[i, k] * x[3 + k]
        x[3 + i] = s * K[i, i]
    for i in range(4, -1, -1):
        s = x[3 + i]
        for k in range(i + 1, 5):
            s -= K[k, i] * x[3 + k]
        x[3 + i] = s * K[i, i]
    for i in range(3):
        s = b[i]
        for j in range(5):
            s -= M[i, 3 + j] * x[3 + j]
        x[i] = s * inv_m


@njit(cache=True, error_model="numpy")
def tool_into(par, fr, out):
    """Tool coordinates ``[p_WE; phi, theta, psi]`` (6,) into ``out`` from the frames of :func:`terms_into`."""
    j = FR_R_W7
    R7 = ((fr[j, 0], fr[j, 1], fr[j, 2]), (fr[j + 1, 0], fr[j + 1, 1], fr[j + 1, 2]), (fr[j + 2, 0], fr[j + 2, 1], fr[j + 2, 2]))
    pe = _mv(R7, _v(par, _TT))
    Re = _mm(R7, _m(par, _RT))
    for i in range(3):
        out[i] = fr[FR_P_W7, i] + pe[i]
    out[3], out[4], out[5] = euler_of(Re[0][0], Re[1][0], Re[2][0], Re[2][1], Re[2][2])


@njit(cache=True, error_model="numpy")
def tool_jacobian_into(par, q, qo, p, J):
    """The tool tip's position ``p_WE`` (3,) m and translational Jacobian ``J`` (3, 8) (m/s per chain-order
    rate: ``v_WE = J qd``) at the chain-order coordinates ``q[qo:qo + 8]``.

    Column j is the tip's velocity for a unit rate of joint j: a world axis for x, y, z; ``a x r`` for
    each revolute joint of axis ``a`` (F_W) through a point at ``r`` from the tip (the Euler joints'
    axes pass through the body origin, the arm joints' through their origins). ``J^T f`` is the
    generalized force of a force ``f`` (N, F_W) at the tip.
    """
    R, a4, a6, R6, r0, a7, R7, r1 = _frames(par, q, qo)
    rE = _add(r1, _mv(R7, _v(par, _TT)))  # the tip from the body origin
    for i in range(3):
        p[i] = q[qo + i] + rE[i]
        for j in range(3):
            J[i, j] = 0.0
        J[i, i] = 1.0
    c3 = _cross((0.0, 0.0, 1.0), rE)
    c4 = _cross(a4, rE)
    c5 = _cross(_col(R, 0), rE)
    c6 = _cross(a6, _sub(rE, r0))
    c7 = _cross(a7, _sub(rE, r1))
    for i in range(3):
        J[i, 3], J[i, 4], J[i, 5], J[i, 6], J[i, 7] = c3[i], c4[i], c5[i], c6[i], c7[i]


@njit(cache=True, error_model="numpy", inline="always")
def tool_point_into(par, y, p, J, v):
    """The tool tip's position ``p`` (3,) m, Jacobian ``J`` (3, 8) and velocity ``v = J qd`` (3,) m/s at
    the chain-order state ``y = [q, qd, ...]`` (the compiled loop's)."""
    tool_jacobian_into(par, y, 0, p, J)
    for i in range(3):
        acc = 0.0
        for j in range(8):
            acc += J[i, j] * y[8 + j]
        v[i] = acc


@njit(cache=True, error_model="numpy")
def mass_and_bias(par, q, qd):
    """``(M (8, 8), h (8,))`` at ``q, qd`` in chain order."""
    M, h = np.zeros((8, 8)), np.zeros(8)
    terms_into(par, q, qd, M, h, np.zeros((8, 3)))
    return M, h


@njit(cache=True, error_model="numpy")
def forward_dynamics(par, q, qd, tau):
    """Accelerations ``M^-1 (tau - h)`` (8,) in chain order."""
    M, h = mass_and_bias(par, q, qd)
    x = np.zeros(8)
    solve_into(M, tau - h, np.zeros((5, 5)), x)
    return x


@njit(cache=True, error_model="numpy")
def tool_coordinates(par, q):
    """Tool coordinates (6,) at ``q`` (8,), chain order."""
    fr = np.zeros((8, 3))
    frames_into(par, q, fr)
    out = np.zeros(6)
    tool_into(par, fr, out)
    return out
