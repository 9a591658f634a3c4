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
