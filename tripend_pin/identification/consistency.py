"""Physically consistent estimates: the least squares of the base parameters under the physical constraints.

For given link masses ``m`` and the anchor's centre of mass (the scale convention of
:mod:`tripend_pin.identification`), a set of base parameters ``x = [h, I, d]`` is physically
consistent when every link ``j`` (``M_j`` the mass above it) has

* ``0 <= a_j <= l_j``:  ``l_j M_j <= h_j <= l_j (m_j + M_j)`` (linear),
* ``J_j >= J_min,j``:   ``I_j - l_j^2 M_j - (h_j - l_j M_j)^2 / m_j >= J_min,j`` (convex: ``I_j`` above a
  parabola in ``h_j``),
* ``d_j >= 0`` (and ``c_j >= 0`` when the base parameters hold the Coulomb friction,
  ``x = [h, I, d, c]``).

These are the physical-consistency conditions of inertial-parameter identification (the
pseudo-inertia matrix positive definite, Wensing et al. 2017, reduce for a planar link of
given mass to ``J > 0``; ``a`` within the link is the geometric bound of a link whose mass
lies between its joints).  The feasible set is convex, so the least squares

    minimise (x - x_ls)^T H (x - x_ls)   subject to the constraints,

``H`` the weighted normal matrix of the fit, has one solution; it is found by SLSQP on the
whitened problem and polished by Newton's method on the KKT equations of its active set,
whose multipliers are then checked (>= 0) and the other constraints re-checked.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import IdentificationError

__all__ = ["ConsistentFit", "consistent_least_squares"]


@dataclasses.dataclass(frozen=True)
class ConsistentFit:
    """The constrained least-squares solution (:func:`consistent_least_squares`).

    Attributes
    ----------
    base : ndarray, shape (3 n,) or (4 n,)
        The consistent base parameters ``[h, I, d]`` (then ``c``).
    active : tuple of str
        The constraints that hold with equality, e.g. ``"J[1] >= 4.5e-08"``, ``"a[2] <= l"``, ``"d[3] >= 0"``.
    multipliers : ndarray, shape (len(active),)
        Their Lagrange multipliers (>= 0, in the objective's units per constraint unit).
    distance : float
        Mahalanobis distance ``sqrt(dx^T cov^-1 dx)`` of the solution from the unconstrained estimate.
    """

    base: np.ndarray
    active: tuple[str, ...]
    multipliers: np.ndarray
    distance: float


class _Constraints:
    """``g(x) >= 0`` over the free base entries, with gradients and Hessians (module docstring)."""

    def __init__(self, x_full: np.ndarray, free: np.ndarray, masses: np.ndarray, l: np.ndarray, anchor: int,
                 floor: np.ndarray) -> None:
        n = masses.size
        self.n, self.x_full, self.free, self.m, self.l, self.floor = n, x_full, free, masses, l, floor
        self.M = np.concatenate([np.cumsum(masses[::-1])[::-1][1:], [0.0]])
        self.pos = {int(c): k for k, c in enumerate(free)}  # full index -> free index
        rows: list[tuple[str, str, int]] = []
        for j in range(n):
            if j != anchor:
                rows += [("a_low", f"a[{j + 1}] >= 0", j), ("a_high", f"a[{j + 1}] <= l", j)]
            rows.append(("J", f"J[{j + 1}] >= {floor[j]:.3g}", j))
            rows.append(("d", f"d[{j + 1}] >= 0", j))
        if x_full.size > 3 * n:
            rows += [("c", f"c[{j + 1}] >= 0", j) for j in range(n)]
        self.rows = rows
        d_scale = max(float(np.max(np.abs(x_full[2 * n:3 * n]))), 1e-12)
        c_scale = max(float(np.max(np.abs(x_full[3 * n:]), initial=0.0)), 1e-12)
        self.scale = np.array([l[j] * (masses[j] + self.M[j]) if k.startswith("a") else
                               l[j] ** 2 * (masses[j] + self.M[j]) if k == "J" else d_scale if k == "d" else c_scale
                               for k, _, j in rows])
        #: full index of the friction entry each ``d`` / ``c`` row bounds
        self._friction = {"d": 2 * n, "c": 3 * n}

    def full(self, z: np.ndarray) -> np.ndarray:
        x = self.x_full.copy()
        x[self.free] = z
        return x

    def values(self, z: np.ndarray) -> np.ndarray:
        x, n = self.full(z), self.n
        out = np.empty(len(self.rows))
        for k, (kind, _, j) in enumerate(self.rows):
            h, I = x[j], x[n + j]
            lM = self.l[j] * self.M[j]
            out[k] = (h - lM if kind == "a_low" else self.l[j] * self.m[j] + lM - h if kind == "a_high"
                      else I - self.l[j] * lM - (h - lM) ** 2 / self.m[j] - self.floor[j] if kind == "J"
                      else x[self._friction[kind] + j])
        return out / self.scale

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        x, n = self.full(z), self.n
        G = np.zeros((len(self.rows), len(self.free)))
        for k, (kind, _, j) in enumerate(self.rows):
            grad = {}
            if kind == "a_low":
                grad[j] = 1.0
            elif kind == "a_high":
                grad[j] = -1.0
            elif kind == "J":
                grad[n + j] = 1.0
                grad[j] = -2.0 * (x[j] - self.l[j] * self.M[j]) / self.m[j]
            else:
                grad[self._friction[kind] + j] = 1.0
            for c, gv in grad.items():
                if c in self.pos:
                    G[k, self.pos[c]] = gv / self.scale[k]
        return G

    def hessian(self, k: int) -> np.ndarray:
        """Hessian of constraint ``k`` (only the inertia constraints are curved)."""
        out = np.zeros((len(self.free), len(self.free)))
        kind, _, j = self.rows[k]
        if kind == "J" and j in self.pos:
            out[self.pos[j], self.pos[j]] = -2.0 / self.m[j] / self.scale[k]
        return out


def consistent_least_squares(base: np.ndarray, hessian: np.ndarray, cov: np.ndarray, masses: np.ndarray,
                             l: np.ndarray, anchor: int, floor: np.ndarray) -> ConsistentFit:
    """The physically consistent base parameters nearest to ``base`` in the least-squares metric ``hessian``.

    Parameters
    ----------
    base : ndarray, shape (3 n,) or (4 n,)
        The unconstrained estimate ``[h, I, d]`` or ``[h, I, d, c]`` (the anchor's ``h`` is fixed by
        the convention).
    hessian : ndarray, shape (3 n, 3 n) or (4 n, 4 n)
        The weighted normal matrix of the least squares in the same units (zero anchor row and column).
    cov : ndarray, same shape as ``hessian``
        Covariance of ``base`` (zero anchor row and column), for the distance.
    masses : ndarray, shape (n,)
        Link masses [kg].
    l : ndarray, shape (n,)
        Link lengths [m].
    anchor : int
        The anchor link (0-based).
    floor : ndarray, shape (n,)
        Smallest inertia ``J_min`` of each link [kg m^2].

    Returns
    -------
    ConsistentFit
        ``base`` itself with no active constraint when it is consistent.

    Raises
    ------
    IdentificationError
        The optimiser found no consistent point (it always exists: the message says which
        constraint stayed violated).
    """
    free = np.array([c for c in range(base.size) if c != anchor])
    con = _Constraints(base, free, masses, l, anchor, floor)
    z_u = base[free]
    H = hessian[np.ix_(free, free)]
    Sigma = cov[np.ix_(free, free)]
    if np.all(con.values(z_u) >= 0):
        return ConsistentFit(base.copy(), (), np.zeros(0), 0.0)
    # whitened: z = z_u + W w, objective |w|^2 (H = W^-T W^-1)
    evals, evecs = np.linalg.eigh(0.5 * (H + H.T))
    evals = np.maximum(evals, evals.max() * 1e-15)
    W = evecs / np.sqrt(evals)
    from scipy.optimize import minimize

    def g(w: np.ndarray) -> np.ndarray:
        return con.values(z_u + W @ w)

    def dg(w: np.ndarray) -> np.ndarray:
        return con.jacobian(z_u + W @ w) @ W

    res = minimize(lambda w: float(w @ w), np.zeros(len(free)), jac=lambda w: 2 * w, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": g, "jac": dg}], options={"maxiter": 500, "ftol": 1e-14})
    z = z_u + W @ res.x
    z, active, lam = _polish(con, H, z_u, z)
    worst = int(np.argmin(con.values(z)))
    if con.values(z)[worst] < -1e-9:
        raise IdentificationError(f"physically impossible estimate: no consistent set found ({con.rows[worst][1]} "
                                  f"stays violated)")
    x = con.full(z)
    dz = z - z_u
    distance = float(np.sqrt(max(dz @ np.linalg.lstsq(Sigma, dz, rcond=1e-14)[0], 0.0)))
    return ConsistentFit(x, tuple(con.rows[k][1] for k in active), lam, distance)


def _polish(con: _Constraints, H: np.ndarray, z_u: np.ndarray,
            z0: np.ndarray) -> tuple[np.ndarray, list[int], np.ndarray]:
    """Newton's method on the KKT equations of the active set, with the set corrected until the KKT signs hold."""
    vals = con.values(z0)
    active = [k for k in range(len(vals)) if vals[k] < 1e-7]
    z = z0
    lam = np.zeros(0)
    for _ in range(4 * len(vals) + 4):
        z, lam = _newton(con, H, z_u, z, active)
        vals = con.values(z)
        inactive = [k for k in range(len(vals)) if k not in active]
        if lam.size and lam.min() < -1e-10 * max(1.0, float(np.abs(lam).max())):
            active.pop(int(np.argmin(lam)))  # a constraint that pulls the wrong way is not active
            continue
        if inactive and min(vals[k] for k in inactive) < -1e-12:
            active.append(min(inactive, key=lambda k: vals[k]))
            continue
        break
    return z, active, lam


def _newton(con: _Constraints, H: np.ndarray, z_u: np.ndarray, z: np.ndarray,
            active: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Stationary point of ``(z - z_u)^T H (z - z_u)`` on ``g_k(z) = 0`` for ``k`` in ``active``."""
    p, m = len(z), len(active)
    if m == 0:
        return z_u.copy(), np.zeros(0)
    G = con.jacobian(z)[active]
    lam = np.linalg.lstsq(G.T, 2 * H @ (z - z_u), rcond=None)[0]
    for _ in range(50):
        G = con.jacobian(z)[active]
        r = np.concatenate([2 * H @ (z - z_u) - G.T @ lam, con.values(z)[active]])
        K = np.zeros((p + m, p + m))
        K[:p, :p] = 2 * H - sum(lam[i] * con.hessian(k) for i, k in enumerate(active))
        K[:p, p:] = -G.T
        K[p:, :p] = G
        step = np.linalg.lstsq(K, -r, rcond=None)[0]
        z, lam = z + step[:p], lam + step[p:]
        if np.abs(step[:p]).max() <= 1e-15 * max(1.0, float(np.abs(z).max())):
            break
    return z, lam
