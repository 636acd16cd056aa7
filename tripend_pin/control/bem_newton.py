"""The Newton step of the BEM solver: a small dense system, by Cramer's rule on plain floats up to 4 unknowns.

The systems are (n_links + 1)-square, solved once per Newton iteration inside the controller's loop,
where list arithmetic beats a LAPACK call by its constant cost; larger ones go to ``np.linalg.solve``.
"""

from __future__ import annotations

import numpy as np

__all__: list[str] = []  # a helper of bem.py


def newton_direction(C: list[list[float]], F: list[float]) -> tuple[list[float], float] | None:
    """Solve the BEM Newton system ``G s = F`` whose ``tau`` column is ``-e_0``; None if singular.

    ``C`` are the other columns of ``G`` (each of length ``nq``).  Rows ``1..nq-1``
    do not involve ``tau``: they give the other unknowns ``x``, by Cramer's rule on
    plain floats for ``nq <= 4`` (``x_j = b . k_j / det`` with the cross products
    ``k_j`` of the other two columns; no LAPACK call overhead) and by
    ``np.linalg.solve`` otherwise.  Row 0 then gives ``s_tau = sum_j C[j][0] x_j - F[0]``.
    Returns ``(x, s_tau)``.
    """
    n = len(F)
    if n == 4:
        (a0, a1, a2, a3), (b0, b1, b2, b3), (c0, c1, c2, c3) = C
        k1 = (b2 * c3 - b3 * c2, b3 * c1 - b1 * c3, b1 * c2 - b2 * c1)  # k_j = C_{j+1} x C_{j+2} (rows 1..3)
        k2 = (c2 * a3 - c3 * a2, c3 * a1 - c1 * a3, c1 * a2 - c2 * a1)
        k3 = (a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1)
        det = a1 * k1[0] + a2 * k1[1] + a3 * k1[2]
        if det == 0.0:
            return None
        _, r1, r2, r3 = F
        x = [(r1 * k1[0] + r2 * k1[1] + r3 * k1[2]) / det,
             (r1 * k2[0] + r2 * k2[1] + r3 * k2[2]) / det,
             (r1 * k3[0] + r2 * k3[1] + r3 * k3[2]) / det]
        return x, a0 * x[0] + b0 * x[1] + c0 * x[2] - F[0]
    if n == 3:
        (a0, a1, a2), (b0, b1, b2) = C
        det = a1 * b2 - b1 * a2
        if det == 0.0:
            return None
        x = [(F[1] * b2 - F[2] * b1) / det, (a1 * F[2] - a2 * F[1]) / det]
        return x, a0 * x[0] + b0 * x[1] - F[0]
    if n == 2:
        (a0, a1), = C
        if a1 == 0.0:
            return None
        x = [F[1] / a1]
        return x, a0 * x[0] - F[0]
    G = np.array(C).T
    try:
        xa = np.linalg.solve(G[1:], np.array(F[1:]))
    except np.linalg.LinAlgError:
        return None
    return xa.tolist(), float(G[0] @ xa) - F[0]
