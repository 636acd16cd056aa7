"""Physically consistent identification: the constrained least squares against independent solutions.

* linear constraints only (``a`` in ``[0, l]``, ``d >= 0``): bounds on ``h`` and ``d``, so the
  solution is ``scipy.optimize.lsq_linear`` with bounds on the Cholesky factor;
* one inertia constraint (``J_1`` at its floor): the KKT equations are linear in the parameters
  for a fixed multiplier, whose root in the multiplier is bracketed and found (``brentq``);
* a record whose unconstrained estimate has ``J_1 < 0`` within its uncertainty: returned, with
  the active constraint listed, close to the plant; a record no consistent set fits: refused.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq, lsq_linear

from tripend_pin import CartPendulum, Parameters
from tripend_pin.errors import IdentificationError
from tripend_pin.identification import BaseFit, IdentificationSettings, fit_record, free_swings
from tripend_pin.identification.consistency import consistent_least_squares

P = Parameters.preset("adjusted")
M = np.array(P.m)
L = np.array(P.l)
ANCHOR = 2
FLOOR = 1e-5 * M * L * L


def _base(p: Parameters) -> np.ndarray:
    m, a, J, l, d = (np.asarray(v) for v in (p.m, p.a, p.J, p.l, p.d))
    M_up = np.array([m[j + 1:].sum() for j in range(len(m))])
    return np.concatenate([m * a + l * M_up, J + m * a * a + l * l * M_up, d])


def _problem(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A seeded SPD normal matrix with the anchor's row and column zero, and a covariance."""
    rng = np.random.default_rng(seed)
    n = 9
    A = rng.normal(size=(40, n)) * np.concatenate([np.full(3, 1.0), np.full(3, 3.0), np.full(3, 10.0)])
    H = A.T @ A
    H[ANCHOR, :] = H[:, ANCHOR] = 0.0
    cov = np.linalg.pinv(H) * 1e-6
    return H, cov


def _objective(H, x, x0):
    return float((x - x0) @ H @ (x - x0))


def test_a_consistent_estimate_is_returned_unchanged():
    H, cov = _problem(0)
    x = _base(P)
    out = consistent_least_squares(x, H, cov, M, L, ANCHOR, FLOOR)
    assert out.active == () and out.distance == 0.0
    np.testing.assert_array_equal(out.base, x)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_linear_constraints_match_bounded_least_squares(seed):
    """``a_2 > l_2`` and ``d_3 < 0`` in the estimate: bounds on ``h_2`` and ``d_3`` (the inertias stay feasible)."""
    H, cov = _problem(seed)
    x = _base(P)
    x[1] += 0.4 * M[1] * L[1]  # a_2 pushed past l_2 (h_2 = m a + l M)
    x[4] += 0.2  # I_2 large enough that J_2 stays positive
    x[8] = -0.002  # d_3 < 0
    out = consistent_least_squares(x, H, cov, M, L, ANCHOR, FLOOR)
    free = [c for c in range(9) if c != ANCHOR]
    M_up = np.array([M[j + 1:].sum() for j in range(3)])
    lo = np.full(9, -np.inf)
    hi = np.full(9, np.inf)
    lo[:3], hi[:3] = L * M_up, L * (M + M_up)
    lo[6:] = 0.0
    R = np.linalg.cholesky(H[np.ix_(free, free)]).T
    ref = lsq_linear(R, R @ x[free], bounds=(lo[free], hi[free]), method="bvls", tol=1e-15).x
    np.testing.assert_allclose(out.base[free], ref, rtol=1e-10, atol=1e-13)
    names = {0: "a[1]", 1: "a[2]", 6: "d[1]", 7: "d[2]", 8: "d[3]"}
    touched = set()
    for c, name in names.items():
        k = free.index(c)
        if abs(ref[k] - lo[c]) <= 1e-12 * max(1.0, abs(lo[c])):
            touched.add(f"{name} >= 0")
        if np.isfinite(hi[c]) and abs(ref[k] - hi[c]) <= 1e-12 * abs(hi[c]):
            touched.add(f"{name} <= l")
    assert set(out.active) == touched and "d[3] >= 0" in touched
    assert np.all(out.multipliers > 0)


@pytest.mark.parametrize("seed", [4, 5])
def test_inertia_constraint_matches_the_kkt_root(seed):
    """``J_1 < 0`` in the estimate: the solution solves ``2 H dx = lambda grad g``, ``g = 0`` (root in lambda)."""
    H, cov = _problem(seed)
    x0 = _base(P)
    x0[3] -= P.J[0] + 0.002  # I_1 lowered: J_1 = -0.002
    out = consistent_least_squares(x0, H, cov, M, L, ANCHOR, FLOOR)
    assert out.active == ("J[1] >= 6.64e-07",)
    free = [c for c in range(9) if c != ANCHOR]
    Hf = H[np.ix_(free, free)]
    M1 = M[1:].sum()
    ih, iI = free.index(0), free.index(3)

    def solve(lam):  # stationarity of (x - x0)^T H (x - x0) - lam g(x), linear in x for fixed lam
        K = 2 * Hf.copy()
        rhs = 2 * Hf @ x0[free]
        K[ih, ih] += 2 * lam / M[0]
        rhs[iI] += lam
        rhs[ih] += 2 * lam * L[0] * M1 / M[0]
        return np.linalg.solve(K, rhs)

    def g(lam):
        z = solve(lam)
        return z[iI] - L[0] ** 2 * M1 - (z[ih] - L[0] * M1) ** 2 / M[0] - FLOOR[0]

    lam = brentq(g, 0.0, 1e3, xtol=1e-16, rtol=1e-15)
    np.testing.assert_allclose(out.base[free], solve(lam), rtol=1e-10, atol=1e-14)
    # no feasible point nearby is better (a convex problem: a local check of the optimum)
    rng = np.random.default_rng(seed)
    best = _objective(H, out.base, x0)
    for _ in range(200):
        y = out.base.copy()
        y[free] += rng.normal(scale=1e-4, size=8)
        hh, II = y[0], y[3]
        if II - L[0] ** 2 * M1 - (hh - L[0] * M1) ** 2 / M[0] >= FLOOR[0] and np.all(y[6:] >= 0):
            assert _objective(H, y, x0) >= best * (1 - 1e-12)


@pytest.fixture(scope="module")
def thin_first_link():
    """A plant whose first link has almost no inertia of its own (J_1 = 5e-5 kg m^2), as a rig's can."""
    plant = CartPendulum.from_parameters(P.replace(J=(5e-5, P.J[1], P.J[2])))
    rng = np.random.default_rng(0)
    rec = free_swings(plant, [np.pi + rng.uniform(-1.0, 1.0, 3) for _ in range(4)], 2.0, counts=4096)
    return plant, rec


def test_never_refused_while_a_consistent_set_fits(thin_first_link):
    plant, rec = thin_first_link
    fit = fit_record(CartPendulum.default(), rec, IdentificationSettings(masses=P.m, anchor_com=P.a[-1]))
    h = fit.shape * (P.m[2] * P.a[2])
    J1 = h[3] - L[0] ** 2 * M[1:].sum() - (h[0] - L[0] * M[1:].sum()) ** 2 / M[0]
    assert J1 < 0  # the unconstrained estimate is impossible ...
    ide = fit.physical()  # ... and the consistent one within its uncertainty is returned
    assert ide.active == ("J[1] >= 6.64e-07",) and ide.adjusted == ("J[1]",)
    assert 0 < ide.distance < 4.0
    assert ide.parameters.J[0] == pytest.approx(FLOOR[0], rel=1e-9)
    np.testing.assert_allclose(ide.parameters.J[1:], plant.parameters.J[1:], rtol=0.01)
    np.testing.assert_allclose(ide.parameters.a, plant.parameters.a, rtol=0.01)


def test_refused_when_no_consistent_set_fits(thin_first_link):
    """A top link 5x too heavy puts a_1 far beyond l_1: beyond the estimate's uncertainty, with the reason."""
    _, rec = thin_first_link
    settings = IdentificationSettings(masses=(P.m[0], P.m[1], 5 * P.m[2]), anchor_com=P.a[-1])
    with pytest.raises(IdentificationError, match=r"physically impossible estimate: centre of mass of link 1 a = "
                                                  r".* outside .* the nearest consistent set \(a\[1\] <= l.*\) "
                                                  r"lies .* standard errors from the estimate, beyond its 95% region"):
        fit_record(CartPendulum.default(), rec, settings).physical()


def test_nearest_consistent_failure_says_why():
    """Base parameters no masses can make consistent (I_1 below l_1^2 M_1 for any masses): a package error."""
    robot = CartPendulum.default()
    shape = _base(P) / (P.m[2] * P.a[2])
    shape[3] = 1e-6  # I_1 ~ 0: J_1 = I_1 - l_1^2 M_1 - m_1 a_1^2 < 0 whatever the masses
    fit = BaseFit(robot, IdentificationSettings(), shape, np.eye(9) * 1e-12, 0.01, 2.0, 100)
    with pytest.raises(IdentificationError, match="no masses and anchor make every link consistent") as info:
        fit.nearest_consistent()
    msg = str(info.value)
    assert "link 1" in msg and "Iteration" not in msg and "Positive directional" not in msg
