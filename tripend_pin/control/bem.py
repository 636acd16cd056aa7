"""Balance equilibrium manifolds (BEM) of the CEIC cascade (report eq. 3.24).

Level ``i`` of the cascade (see :mod:`tripend_pin.control.cascade`) has the
actuated coordinate ``q_i`` (``q_0 = x_c``, ``q_i = theta_i``) and the unactuated
coordinates ``q[i+1:]``.  Its BEM is the configuration of ``q[i+1:]`` that is
instantaneously at rest (zero velocity and acceleration) while ``q_i``
accelerates at the virtual control ``w`` and the lower coordinates keep their
present position and velocity.  The level equations ``D^(i) a[i:] + H^(i) = B^(i) tau``
are the full dynamics with ``a[:i]`` eliminated, so the BEM is equivalently the
root ``y = (a[:i], tau, q[i+1:])`` (``nq`` unknowns) of the ``nq`` equations

    F(y) = M(q^e) [a[:i]; w; 0] + h(q^e, [v[:i+1]; 0]) - e_0 tau = 0,
    q^e = [q[:i+1]; q[i+1:]],

whose Jacobian comes from Pinocchio's analytic RNEA derivatives:
``dF/da[:i] = M[:, :i]``, ``dF/dtau = -e_0``, ``dF/dq[i+1:] = d(rnea)/dq[:, i+1:]``.

Level 0 has a closed form (derived in docs/ceic.md): in absolute angles the
cart row of ``M`` and the gravity torque of link ``j`` depend on ``theta_j``
only, ``M_0j = P_j cos(theta_j) - Q_j sin(theta_j)`` and
``g_j = g0 (P_j sin(theta_j) + Q_j cos(theta_j))`` with ``(P_j, Q_j)`` read
at ``q = 0``; each link row of ``F`` decouples and gives

    theta_j^e = atan2(w P_j + g0 Q_j, w Q_j - g0 P_j)      (upright branch),

i.e. every link leans along the effective gravity ``(w, g0)``; for the report's
links (``Q_j = 0``, ``P_j < 0``) ``theta_j^e = -atan(w / g0)``.

The BEM rates follow from the implicit function theorem,
``dy/dt = -F_y^-1 (F_q[:, :i+1] v[:i+1] + F_v[:, :i+1] a[:i+1] + M[:, i] dw/dt)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy import optimize

from .._validate import as_count, as_scalar, as_vector, positive
from ..errors import ArgumentError, ControlError, ParameterError
from ..model import CartPendulum, check_robot
from ..native import CascadeKernels, engine_for
from .bem_newton import newton_direction

__all__ = ["BEMSolution", "BEMSolver", "bem_level0"]


@dataclass(frozen=True)
class BEMSolution:
    """One balance equilibrium of level ``level``.

    Attributes
    ----------
    level : int
        Cascade level ``i`` (0 .. n_links-1).
    q_u : ndarray, shape (nq-i-1,)
        Equilibrium of the unactuated coordinates ``q[i+1:]`` [rad].
    tau : float
        Cart force holding the equilibrium [N].
    a_low : ndarray, shape (i,)
        Accelerations of the eliminated coordinates ``q[:i]`` at the equilibrium.
    residual : float
        Infinity norm of ``F`` at the solution.
    iterations : int
        Newton iterations used (0 for the closed form).
    """

    level: int
    q_u: np.ndarray
    tau: float
    a_low: np.ndarray
    residual: float
    iterations: int

    @property
    def y(self) -> np.ndarray:
        """The stacked unknowns ``(a[:i], tau, q[i+1:])``, shape (nq,)."""
        return np.concatenate([self.a_low, [self.tau], self.q_u])


class BEMSolver:
    """Newton solver of the BEM of every level, warm-started from its previous solution.

    Parameters
    ----------
    robot : CartPendulum
        The controller's model.
    tol : float
        Convergence threshold on ``max |F|`` [N or N m]; checked at every call.
    max_iter : int
        Newton iterations before falling back to ``scipy.optimize.root``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ParameterError
        ``tol`` not > 0, ``max_iter`` not an integer >= 1, or a model without gravity.
    ControlError
        The model's relative-angle map ``T^-1`` is not ``diag(1, L^-1)`` lower
        bidiagonal (the Newton hot path relies on it).

    Attributes
    ----------
    g0 : float
        Magnitude of the model's gravity [m/s^2].
    last_iterations : int
        Newton iterations of the last solve (``max_iter`` when the fallback was used).
    native : CascadeKernels or None
        The compiled Newton iteration where the native engine serves the robot, else None
        (Pinocchio's RNEA derivatives); both take the same iterates up to round-off.

    Notes
    -----
    One solver keeps one warm start per level: use one solver per controller
    (and per simulation), and :meth:`reset` before a new run.
    """

    def __init__(self, robot: CartPendulum, tol: float = 1e-10, max_iter: int = 12) -> None:
        check_robot(robot)
        self.robot = robot
        self.tol = positive("tol", tol)
        self.max_iter = as_count("max_iter", max_iter, 1)
        self.kernels = robot.kernels()  # this solver's own workspace (Pinocchio data)
        maps = robot.maps
        self._warm: dict[int, list[float]] = {}
        nq = robot.nq
        self._e0 = np.zeros(nq)
        self._e0[0] = 1.0
        q0 = np.zeros(nq)
        M0 = robot.mass_matrix(q0)
        self.g0 = float(np.linalg.norm(robot.model.gravity.linear))
        if self.g0 <= 0.0:
            raise ParameterError("the model has no gravity: the balance equilibria are undefined")
        self._P = M0[0, 1:].copy()
        self._Q = robot.gravity(q0)[1:] / self.g0
        self._M00 = float(M0[0, 0])
        self._D0 = robot.damping_matrix()[0].copy()
        self.last_iterations = 0
        qt = np.linspace(0.1, 0.4, nq)
        da = pin.computeRNEADerivatives(robot.model, self.kernels.data, qt, qt, qt)[2]
        self._full_da = bool(np.allclose(da, da.T, rtol=0.0, atol=1e-14) and abs(da[-1, 0]) > 0.0)
        # plain floats of the Newton hot path (see _newton): T^-1 = diag(1, L^-1) is lower bidiagonal
        # (relative angle = difference of absolute angles); the damping is diagonal (CoordinateMaps.damping)
        Ti = maps.Tinv
        if not (np.array_equal(Ti, np.tril(np.triu(Ti, -1))) and np.array_equal(Ti[0], self._e0)
                and np.array_equal(Ti[:, 0], self._e0) and maps.phi[0] == 0.0):
            raise ControlError("the BEM solver needs T^-1 = diag(1, L^-1) lower bidiagonal")
        self._td = np.diag(Ti).tolist()  # T^-1[k, k]
        self._ts = np.diag(Ti, -1).tolist()  # T^-1[k + 1, k]
        self._dd = maps.damping.tolist()
        self._phi = maps.phi.tolist()
        self._tau = self.kernels.data.tau  # a view, refreshed by every RNEA call
        self._buffers = [(np.zeros(nq), np.zeros(nq), np.zeros(nq)) for _ in range(nq)]  # Pinocchio inputs
        # a residual below which Newton's next residual is expected under tol (quadratic convergence):
        # that one is first evaluated with plain RNEA, a third of the derivative call
        self.rnea_below = 10.0 * math.sqrt(self.tol)
        self.native = None if (engine := engine_for(robot)) is None else CascadeKernels(engine)

    def reset(self) -> None:
        """Forget the warm starts."""
        self._warm.clear()

    # ------------------------------------------------------------------ residual and Jacobians
    def residual(self, level: int, y: np.ndarray, q: np.ndarray, v: np.ndarray, w: float):
        """The BEM equations of ``level`` at the stacked unknowns ``y`` (the module docstring's ``F``).

        The array reference of the float Newton in :meth:`solve_stacked` (which a test ties to it)
        and the residual of the fallback and of :meth:`rate`; no validation.

        Parameters
        ----------
        level : int
            Cascade level ``i`` (0 .. n_links-1).
        y : ndarray, shape (nq,)
            ``(a[:i], tau, q[i+1:])``.
        q, v : ndarray, shape (nq,)
            Present state (absolute).
        w : float
            Virtual acceleration of ``q_level``.

        Returns
        -------
        F : ndarray, shape (nq,)
            The residual.
        J : ndarray, shape (nq, nq)
            ``dF/dy``.
        Fq, Fv, M : ndarray, shape (nq, nq)
            Partial derivatives of ``M a + h`` in ``q``, ``v`` and ``a`` (absolute coordinates).
        """
        nq = self.robot.nq
        qe = q.copy()
        qe[level + 1:] = y[level + 1:]
        ve = np.zeros(nq)
        ve[:level + 1] = v[:level + 1]
        a = np.zeros(nq)
        a[:level] = y[:level]
        a[level] = w
        k, m = self.kernels, self.kernels.maps
        vr = m.Tinv @ ve
        dq, dv, da = pin.computeRNEADerivatives(k.model, k.data, k.q_rel(qe), vr, m.Tinv @ a)
        if not self._full_da:
            da = np.triu(da) + np.triu(da, 1).T
        F = m.TinvT @ (k.data.tau + m.damping * vr)
        F[0] -= y[level]
        Fq = m.TinvT @ dq @ m.Tinv
        Fv = m.TinvT @ (dv + np.diag(m.damping)) @ m.Tinv
        M = m.TinvT @ da @ m.Tinv
        J = np.empty((nq, nq))
        J[:, :level] = M[:, :level]
        J[:, level] = -self._e0
        J[:, level + 1:] = Fq[:, level + 1:]
        return F, J, Fq, Fv, M

    # ------------------------------------------------------------------ solvers
    def closed_form(self, q: np.ndarray, v: np.ndarray, w: float) -> BEMSolution:
        """Level-0 BEM in closed form (module docstring); angles nearest to the current ones.

        Parameters
        ----------
        q, v : ndarray, shape (nq,)
            Present configuration and velocity (absolute angles); ``q[1:]`` picks
            the turn of each angle, ``v[0]`` enters the cart damping force.
        w : float
            Virtual cart acceleration [m/s^2].

        Returns
        -------
        BEMSolution
            Level 0: ``q_u`` the balanced link angles [rad], ``tau`` the cart force [N].
        """
        g0 = self.g0
        th = np.arctan2(w * self._P + g0 * self._Q, w * self._Q - g0 * self._P)
        cur = q[1:]
        th = th + 2.0 * np.pi * np.round((cur - th) / (2.0 * np.pi))
        tau = self._M00 * w + self._D0[0] * v[0]
        return BEMSolution(0, th, float(tau), np.zeros(0), 0.0, 0)

    def first_angle(self, q: Sequence[float], w: float) -> float:
        """Level-0 BEM angle of link 1 only, nearest to ``q[1]`` (hot path of the controller; no validation).

        Parameters
        ----------
        q : sequence of float, shape (nq,)
            Present configuration (absolute angles); only ``q[1]`` is used.
        w : float
            Virtual cart acceleration [m/s^2].

        Returns
        -------
        float
            Balanced angle of link 1 [rad], on the turn nearest ``q[1]``.
        """
        P, Q = self._P[0], self._Q[0]
        th = math.atan2(w * P + self.g0 * Q, w * Q - self.g0 * P)
        return th + 2.0 * math.pi * round((q[1] - th) / (2.0 * math.pi))

    def _newton(self, level: int, y0: list[float], q: list[float], v: list[float], w: float):
        """Newton's method on ``F(y) = 0`` from ``y0``: ``(y, max |F|, iterations)``, iterations -1 if it fails.

        The iterates are those of Newton on ``F(y)`` with the Jacobian of the module
        docstring, computed on plain floats in Pinocchio's relative coordinates
        ``qr = T^-1 (q - phi)``.  With ``q[:i+1]`` fixed, the unknown angles
        ``q[i+1:]`` are an affine function of ``u = qr[i+1:]`` (``T`` is lower
        triangular), and since ``T[0] = e_0`` the equations ``T^T F = tau_rel +
        D_rel vr - e_0 tau`` keep the ``-e_0`` column.  Newton's steps are invariant
        under such affine changes of unknowns and linear changes of equations, so
        the Jacobian of ``(a[:i], tau, u)`` is ``[M_rel T^-1[:, :i], -e_0, d tau_rel / d qr[:, i+1:]]``
        with no product for ``u``.  Rows ``1..nq-1`` do not involve ``tau`` and give
        the other unknowns; row 0 then gives ``tau``.  The convergence test stays
        ``max |F| <= tol`` on ``F = T^-T (T^T F)``.  ``T^-1`` is lower bidiagonal:
        every product with it has at most two terms per entry.
        """
        i = level
        n = len(q)
        model, data, tol, tau_rel = self.kernels.model, self.kernels.data, self.tol, self._tau
        td, ts, phi, dd = self._td, self._ts, self._phi, self._dd
        # Pinocchio's inputs: relative coordinates of qe = [q[:i+1], y[i+1:]], ve = [v[:i+1], 0] and
        # ae = [a[:i], w, 0] (T^-1 bidiagonal, td[0] = 1, phi[0] = 0; the entries of ve, ae past row i+1 stay 0)
        qbuf, vbuf, abuf = self._buffers[i]
        a_low, tau = y0[:i], y0[i]
        ae = a_low + [w]
        qbuf[0], vbuf[0], abuf[0] = q[0], v[0], ae[0]
        Dv = [dd[0] * v[0]]  # D_rel vr, nonzero in rows 0..i+1 only
        d0 = q[i] - phi[i]
        for k in range(1, i + 1):
            vk = td[k] * v[k] + ts[k - 1] * v[k - 1]
            vbuf[k], abuf[k] = vk, td[k] * ae[k] + ts[k - 1] * ae[k - 1]
            qbuf[k] = td[k] * (q[k] - phi[k]) + ts[k - 1] * (q[k - 1] - phi[k - 1])
            Dv.append(dd[k] * vk)
        vk = ts[i] * v[i]
        vbuf[i + 1], abuf[i + 1] = vk, ts[i] * w
        Dv.append(dd[i + 1] * vk)
        u = []  # the unknowns qr[i+1:]
        for k in range(i + 1, n):
            dk = y0[k] - phi[k]
            u.append(td[k] * dk + ts[k - 1] * d0)
            qbuf[k] = u[-1]
            d0 = dk
        full, cheap = self._full_da, False
        it, res, ok = 0, math.nan, False
        while True:
            if cheap:  # probably converged: the residual alone first
                pin.rnea(model, data, qbuf, vbuf, abuf)
            else:
                dq, _, M = pin.computeRNEADerivatives(model, data, qbuf, vbuf, abuf)
            F = tau_rel.tolist()
            for k, dv in enumerate(Dv):
                F[k] += dv
            F[0] -= tau
            res = abs(td[-1] * F[-1])  # max |T^-T F|
            for k in range(n - 1):
                f = abs(td[k] * F[k] + ts[k] * F[k + 1])
                if f > res:
                    res = f
            if res <= tol:
                if sum(F) == sum(F):  # no NaN
                    ok = True
                    break
                res = math.nan
            if it == self.max_iter:
                break
            if cheap:
                cheap = False
                continue  # the derivatives at the same point
            # the Jacobian's columns: d tau_rel / d qr_j for j > i, and for j < i (M_rel symmetric)
            # M_rel T^-1[:, j] = td[j] M_rel[j] + ts[j] M_rel[j + 1], which is M_rel[0] for j = 0
            cols = dq.T.tolist()[i + 1:]
            if i:
                if not full:
                    M = np.triu(M) + np.triu(M, 1).T
                Ml = M.tolist()
                cols = [Ml[0]] + [[td[j] * a + ts[j] * b for a, b in zip(Ml[j], Ml[j + 1])]
                                  for j in range(1, i)] + cols
            step = newton_direction(cols, F)
            if step is None:
                break
            x, s_tau = step
            tau -= s_tau
            for k in range(n - i - 1):
                u[k] -= x[i + k]
                qbuf[i + 1 + k] = u[k]
            if i:
                for j in range(i):
                    ae[j] = a_low[j] = a_low[j] - x[j]
                abuf[0] = ae[0]
                for k in range(1, i + 1):
                    abuf[k] = td[k] * ae[k] + ts[k - 1] * ae[k - 1]
            it += 1
            cheap = res < self.rnea_below
        if it == 0:
            return y0, res, (0 if ok else -1)
        y = a_low + [tau]
        dk = q[i] - phi[i]  # back to absolute angles: d[k] = (qr[k] - ts[k-1] d[k-1]) / td[k]
        for k in range(n - i - 1):
            dk = (u[k] - ts[i + k] * dk) / td[i + 1 + k]
            y.append(dk + phi[i + 1 + k])
        return y, res, (it if ok else -1)

    def _fallback(self, level: int, y0: np.ndarray, q: np.ndarray, v: np.ndarray, w: float):
        def fun(y):
            return self.residual(level, y, q, v, w)[:2]

        sol = optimize.root(fun, y0, jac=True, method="hybr", tol=1e-14)
        F = self.residual(level, sol.x, q, v, w)[0]
        return sol.x, float(np.max(np.abs(F)))

    def solve(self, level: int, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
              w: float, guess: Sequence[float] | np.ndarray | None = None) -> BEMSolution:
        """BEM of ``level`` for the state ``(q, v)`` and the virtual acceleration ``w`` of ``q_level``.

        Newton from ``guess`` (shape (nq,), the stacked ``(a[:i], tau, q[i+1:])``),
        else from the previous solution of this level, else from the level-0
        closed form; ``scipy.optimize.root`` (hybrid Powell) when Newton fails.

        Parameters
        ----------
        level : int
            Cascade level ``i``, ``0 .. n_links - 1``.
        q, v : array_like, shape (nq,)
            Present configuration and velocity (absolute angles).
        w : float
            Virtual acceleration of ``q_level`` ([m/s^2] for level 0, [rad/s^2] above).
        guess : array_like, shape (nq,), optional
            Newton start ``(a[:i], tau, q[i+1:])``; default the warm start.

        Returns
        -------
        BEMSolution
            The equilibrium (also stored as this level's next warm start).

        Raises
        ------
        ArgumentError
            ``level`` not an integer in ``0 .. n_links - 1``.
        ShapeError, NonFiniteError
            Bad ``q``, ``v``, ``w`` or ``guess``.
        ControlError
            When no equilibrium with ``max |F| <= tol`` is found, or when the
            equilibrium found is on another branch (a link more than pi/2 away
            from its present angle).
        """
        nq = self.robot.nq
        level = as_count("level", level, 0, ArgumentError)
        if not level < nq - 1:
            raise ArgumentError(f"level must be in 0..{nq - 2} (level {nq - 1} is fully actuated), got {level}")
        q = as_vector("q", q, nq)
        v = as_vector("v", v, nq)
        w = as_scalar("w", w)
        y0 = as_vector("guess", guess, nq) if guess is not None else None
        y, res, it = self.solve_stacked(level, q, v, w, y0)
        return BEMSolution(level, np.array(y[level + 1:]), float(y[level]), np.array(y[:level]), res, it)

    def _initial_guess(self, level: int, q: np.ndarray, v: np.ndarray, w: float) -> np.ndarray:
        c = self.closed_form(q, v, 0.0)
        y0 = np.zeros(self.robot.nq)
        y0[level] = c.tau
        y0[level + 1:] = q[level + 1:]
        return y0

    def solve_stacked(self, level: int, q: np.ndarray, v: np.ndarray, w: float,
                      y0: np.ndarray | None = None) -> tuple[list[float], float, int]:
        """:meth:`solve` without validation (hot path of the controller).

        Parameters
        ----------
        level : int
            Cascade level ``i``, ``0 .. n_links - 1``.
        q, v : ndarray, shape (nq,)
            Present configuration and velocity (float arrays, absolute angles).
        w : float
            Virtual acceleration of ``q_level``.
        y0 : ndarray, shape (nq,), optional
            Newton start; None: the warm start of this level (else the closed form).

        Returns
        -------
        y : list of float, length nq
            The stacked solution ``(a[:i], tau, q[i+1:])``.
        residual : float
            ``max |F|`` at ``y``.
        iterations : int
            Newton iterations (``max_iter`` when the fallback was used).

        Raises
        ------
        ControlError
            No equilibrium with ``max |F| <= tol`` on the present branch (see :meth:`solve`).
        """
        guess: list[float] | None
        if y0 is None:
            guess = self._warm.get(level)
            if guess is None:
                guess = self._initial_guess(level, q, v, w).tolist()
        else:
            guess = y0.tolist()
        ql = q.tolist()
        if self.native is None:
            y, res, it = self._newton(level, guess, ql, v.tolist(), w)
        else:  # the compiled iteration: the same iterates up to round-off
            it = self.native.newton(level, guess, q, v, w, self.tol, self.max_iter)
            y, res = (guess if it <= 0 else self.native.y.tolist()), self.native.residual
        if it < 0 or not self._same_branch(level, y, ql):
            starts = [np.array(guess), self._initial_guess(level, q, v, w)]
            for start in starts:
                ya, res = self._fallback(level, start, q, v, w)
                y = ya.tolist()
                it = self.max_iter
                if res <= self.tol and self._same_branch(level, y, ql):
                    break
            else:
                why = (f"residual {res:.3g} > tol {self.tol:.1g}" if not res <= self.tol else
                       "the only equilibria found turn a link by more than pi/2 from its present angle")
                raise ControlError(
                    f"no balance equilibrium of cascade level {level} found for virtual acceleration "
                    f"w = {w:.6g} at q = {np.array2string(q, precision=4)}: {why} "
                    "(the links are too far from upright, or the virtual control is too large)")
        self._warm[level] = y
        self.last_iterations = it
        return y, res, it

    @staticmethod
    def _same_branch(level: int, y: list[float], q: list[float]) -> bool:
        """Every unknown angle within pi/2 of the present one (False for NaN as well)."""
        half = 0.5 * math.pi
        for yk, qk in zip(y[level + 1:], q[level + 1:]):
            if not abs(yk - qk) < half:
                return False
        return True

    # ------------------------------------------------------------------ rates
    def rate(self, solution: BEMSolution, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
             w: float, a_low: Sequence[float] | np.ndarray, w_dot: float) -> np.ndarray:
        """Time derivative of the stacked BEM unknowns by the implicit function theorem.

        Parameters
        ----------
        solution : BEMSolution
            A solution of level ``i`` at ``(q, v, w)``.
        q, v : array_like, shape (nq,)
            Present configuration and velocity (absolute angles).
        w : float
            The virtual acceleration the solution was computed for.
        a_low : array_like, shape (i+1,)
            Present accelerations of ``q[:i+1]``.
        w_dot : float
            Time derivative of ``w``.

        Returns
        -------
        ndarray, shape (nq,)
            ``d/dt (a[:i], tau, q[i+1:])``; the last ``nq-i-1`` entries are the
            BEM velocities of the unactuated coordinates.

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``q``, ``v``, ``w``, ``a_low`` or ``w_dot``.
        """
        nq = self.robot.nq
        i = solution.level
        q = as_vector("q", q, nq)
        v = as_vector("v", v, nq)
        a_low = as_vector("a_low", a_low, i + 1)
        return self.stacked_rate(i, solution.y, q, v, as_scalar("w", w), a_low, as_scalar("w_dot", w_dot))

    def stacked_rate(self, i: int, y: np.ndarray, q: np.ndarray, v: np.ndarray, w: float,
                     a_low: np.ndarray, w_dot: float) -> np.ndarray:
        """:meth:`rate` without validation, for the stacked unknowns ``y`` (nq,) of level ``i``.

        Parameters
        ----------
        i : int
            Cascade level.
        y : ndarray, shape (nq,)
            Stacked solution ``(a[:i], tau, q[i+1:])``.
        q, v : ndarray, shape (nq,)
            Present configuration and velocity (absolute angles).
        w : float
            Virtual acceleration of ``q_i``.
        a_low : ndarray, shape (i+1,)
            Present accelerations of ``q[:i+1]``.
        w_dot : float
            Time derivative of ``w``.

        Returns
        -------
        ndarray, shape (nq,)
            ``d/dt (a[:i], tau, q[i+1:])``.
        """
        _, J, Fq, Fv, M = self.residual(i, y, q, v, w)
        s_dot = Fq[:, :i + 1] @ v[:i + 1] + Fv[:, :i + 1] @ a_low + M[:, i] * w_dot
        return -np.linalg.solve(J, s_dot)


def bem_level0(robot: CartPendulum, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
               w: float) -> BEMSolution:
    """Closed-form level-0 BEM: link angles balanced under the cart acceleration ``w``.

    Parameters
    ----------
    robot : CartPendulum
        The model.
    q, v : array_like, shape (nq,)
        Present state (only ``x_c'`` and, to pick the nearest turn, ``theta`` matter).
    w : float
        Cart acceleration [m/s^2].

    Returns
    -------
    BEMSolution
        ``q_u`` (shape (n_links,)) are the balanced link angles,
        ``tau`` the cart force of that equilibrium.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ShapeError, NonFiniteError
        Bad ``q``, ``v`` or ``w``.
    ParameterError
        A model without gravity.

    Examples
    --------
    >>> from tripend_pin import CartPendulum
    >>> sol = bem_level0(CartPendulum.default(), [0, 0, 0, 0], [0, 0, 0, 0], 9.81)
    >>> bool(abs(sol.q_u[0] + np.pi / 4) < 1e-12)
    True
    """
    check_robot(robot)
    q = as_vector("q", q, robot.nq)
    v = as_vector("v", v, robot.nq)
    return BEMSolver(robot).closed_form(q, v, as_scalar("w", w))
