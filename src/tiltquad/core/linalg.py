"""Small dense linear algebra as kernels (Numba's ``@`` and ``solve`` call LAPACK, far too slow at this size)."""

import numpy as np

from .kernel import kernel


@kernel(inline=True)
def cholesky_solve_into(M, b, L, y, x):
    """Solve ``M x = b`` for symmetric positive definite M (n, n); L (n, n) and y (n,) are scratch.

    L's diagonal holds the reciprocals of the Cholesky factor's diagonal.
    """
    n = M.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = 1.0 / np.sqrt(s)
            else:
                L[i, j] = s * L[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s * L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s * L[i, i]


@kernel(inline=True)
def gram_into(J, lam2, out):
    """``out = J J^T + lam2 I`` (m, m) for J (m, n)."""
    m, n = J.shape
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for c in range(n):
                s += J[i, c] * J[j, c]
            out[i, j] = s
            out[j, i] = s
        out[i, i] += lam2


@kernel(inline=True)
def _active_gram_into(C, HC, active, n_act, n, Ms):
    """``Ms[a, b] = C[active[a], :n] . HC[active[b], :n]`` for the first ``n_act`` active constraints
    (symmetric: ``HC`` holds the rows of ``H^-1 C^T``), the matrix of both the dual step and the polish."""
    for a in range(n_act):
        for b in range(a + 1):
            s = 0.0
            for j in range(n):
                s += C[active[a], j] * HC[active[b], j]
            Ms[a, b] = s
            Ms[b, a] = s


@kernel
def solve_qp_into(Hinv, g, C, d, m, tol, max_iter, x):
    """Strictly convex QP ``min 1/2 x^T H x + g^T x`` s.t. ``C[:m] x <= d[:m]``, by the dual active-set
    method of Goldfarb and Idnani (1983); the solution into ``x`` (n,). Returns the number of
    iterations, or -1 if the constraints are infeasible, -2 if ``max_iter`` was reached.

    ``Hinv`` (n, n) is ``H^-1``. Starting from the unconstrained minimum ``-H^-1 g``, each step adds
    the most violated constraint (violation above ``tol``), raising its multiplier until it is
    met exactly or an active multiplier reaches zero (that constraint is dropped), so the iterates
    stay dual feasible and the first primal feasible one is optimal. The small systems of the
    active set are solved afresh at each step (no factor updates: n and the active set are small),
    and at the end the active set's multipliers once more from scratch, which removes the
    rounding the incremental steps accumulate.
    """
    n = Hinv.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s -= Hinv[i, j] * g[j]
        x[i] = s
    if m == 0:
        return 0
    HC = np.empty((m, n))  # H^-1 c_i, each constraint's primal direction
    for r in range(m):
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += Hinv[i, j] * C[r, j]
            HC[r, i] = s
    active = np.empty(n, np.int64)
    lam = np.zeros(n)
    n_act = 0
    Ms, Ls, ys, rr, rhs = np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n)
    z = np.empty(n)
    is_active = np.zeros(m, np.bool_)
    x0 = x.copy()
    polished = False
    for it in range(max_iter):
        p, worst = -1, tol
        for r in range(m):
            if not is_active[r]:
                v = -d[r]
                for j in range(n):
                    v += C[r, j] * x[j]
                if v > worst:
                    p, worst = r, v
        if p < 0:
            if polished or n_act == 0:
                return it
            # polish: the multipliers of the final active set solved afresh (the steps' updates
            # drift), x from them, and one more look for a violated constraint
            _active_gram_into(C, HC, active, n_act, n, Ms)
            for a in range(n_act):
                s = -d[active[a]]
                for j in range(n):
                    s += C[active[a], j] * x0[j]
                rhs[a] = s
            cholesky_solve_into(Ms[:n_act, :n_act], rhs[:n_act], Ls[:n_act, :n_act], ys[:n_act], lam[:n_act])
            for j in range(n):
                s = x0[j]
                for a in range(n_act):
                    s -= lam[a] * HC[active[a], j]
                x[j] = s
            for _ in range(2):  # iterative refinement on the active constraints' residuals
                for a in range(n_act):
                    s = -d[active[a]]
                    for j in range(n):
                        s += C[active[a], j] * x[j]
                    rhs[a] = s
                cholesky_solve_into(Ms[:n_act, :n_act], rhs[:n_act], Ls[:n_act, :n_act], ys[:n_act], rr[:n_act])
                for a in range(n_act):
                    lam[a] += rr[a]
                for j in range(n):
                    s = 0.0
                    for a in range(n_act):
                        s += rr[a] * HC[active[a], j]
                    x[j] -= s
            polished = True
            continue
        polished = False
        lam_p = 0.0
        while True:
            # dual direction r of the active multipliers (C_S H^-1 C_S^T r = -C_S H^-1 c_p) and the
            # primal direction z = H^-1 (c_p + C_S^T r), along which the active constraints stay put
            _active_gram_into(C, HC, active, n_act, n, Ms)
            for a in range(n_act):
                s = 0.0
                for j in range(n):
                    s += C[active[a], j] * HC[p, j]
                rhs[a] = -s
            if n_act > 0:
                cholesky_solve_into(Ms[:n_act, :n_act], rhs[:n_act], Ls[:n_act, :n_act], ys[:n_act], rr[:n_act])
            for j in range(n):
                s = HC[p, j]
                for a in range(n_act):
                    s += rr[a] * HC[active[a], j]
                z[j] = s
            denom = 0.0
            viol = -d[p]
            for j in range(n):
                denom += C[p, j] * z[j]
                viol += C[p, j] * x[j]
            t_full = viol / denom if denom > 1e-14 * (1.0 + abs(viol)) else np.inf
            t_part, drop = np.inf, -1
            for a in range(n_act):
                if rr[a] < -1e-14:
                    ta = lam[a] / (-rr[a])
                    if ta < t_part:
                        t_part, drop = ta, a
            if t_full == np.inf and t_part == np.inf:
                return -1
            t = min(t_full, t_part)
            for j in range(n):
                x[j] -= t * z[j]
            for a in range(n_act):
                lam[a] += t * rr[a]
            lam_p += t
            if t_part < t_full:
                is_active[active[drop]] = False
                for a in range(drop, n_act - 1):
                    active[a] = active[a + 1]
                    lam[a] = lam[a + 1]
                n_act -= 1
                continue
            if n_act == n:  # cannot happen for a consistent problem: n independent constraints already active
                return -1
            active[n_act] = p
            lam[n_act] = lam_p
            is_active[p] = True
            n_act += 1
            break
    return -2
