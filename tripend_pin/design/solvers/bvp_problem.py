"""The boundary value problem of a manoeuvre: the links' internal dynamics and its analytic Jacobians.

:class:`BVPProblem` holds the robot's kernels, the cart series and the boundary
states; it evaluates the right-hand side ``eta'' = beta_f(eta, eta') + beta_g(eta) u(t, p)``
(report eq. 2.9) and its derivatives from Pinocchio's RNEA derivatives, for the
collocation solver (:mod:`~tripend_pin.design.solvers.bvp`) and multiple shooting
(:mod:`~tripend_pin.design.solvers.shooting`).  Its integrations (:meth:`BVPProblem.flow`,
:meth:`BVPProblem.trajectory`) run in the compiled engine (:mod:`tripend_pin.native`) when
it serves the robot, else through :func:`scipy.integrate.solve_ivp` on Pinocchio; both are
DOP853 with the same step-size control.  :class:`BVPOptions` are the solver's settings.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.integrate import solve_ivp

from ..._validate import as_count, positive
from ...errors import DesignError
from ...kernels import Kernels
from ...model import CartPendulum, check_robot
from ...native import engine_for
from ..results.series import CartSeries

__all__ = ["BVPOptions", "BVPProblem"]


def _node_terms(prob: BVPProblem, y: np.ndarray, u: np.ndarray, jac: bool):
    """Link accelerations (and Jacobians) at every mesh node; y (2n, m), u (m,).

    Returns ``acc (n, m)``, ``dy (n, 2n, m)`` and ``du (n, m)`` (None without ``jac``);
    one call of the compiled engine, else one Pinocchio pass per node
    (:meth:`Kernels.link_accelerations`) with the rest vectorised.
    """
    if prob.engine is not None:
        out = prob.engine.link_batch(y.T, u, jac)
        if not jac:
            return out[0].T, None, None
        return out[0].T, np.moveaxis(out[1], 0, 2), out[2].T
    kernels = prob.kernels
    n, nq = kernels.n_links, kernels.nq
    m = y.shape[1]
    Q = np.zeros((m, nq))
    V = np.zeros((m, nq))
    Q[:, 1:] = y[:n].T
    V[:, 1:] = y[n:].T
    acc, dq, dv, du = kernels.link_accelerations(Q, V, np.asarray(u, float), jac)
    if not jac:
        return acc.T, None, None
    dy = np.empty((n, 2 * n, m))
    dy[:, :n] = np.moveaxis(dq[:, :, 1:], 0, 2)
    dy[:, n:] = np.moveaxis(dv[:, :, 1:], 0, 2)
    return acc.T, dy, du.T


@dataclasses.dataclass(frozen=True)
class BVPOptions:
    """Settings of the BVP solver of :func:`design` (validated on construction).

    Attributes
    ----------
    nodes : int
        Initial number of mesh nodes (linear interpolation of the boundary states), >= 3.
    tol : float
        :func:`scipy.integrate.solve_bvp` relative residual tolerance, > 0.
    max_nodes : int
        :func:`scipy.integrate.solve_bvp` mesh limit, >= ``nodes``.
    polish : bool
        Refine ``p`` by Newton's method on multiple shooting so that the forward
        simulation meets the end state (recommended).
    allow_unconverged : bool
        Return the unconverged result (``success=False``) instead of raising.

    Raises
    ------
    ParameterError
        A count or tolerance out of range.
    """

    nodes: int = 51
    tol: float = 1e-6
    max_nodes: int = 50000
    polish: bool = True
    allow_unconverged: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", as_count("nodes", self.nodes, 3))
        object.__setattr__(self, "tol", positive("tol", self.tol))
        object.__setattr__(self, "max_nodes", as_count("max_nodes", self.max_nodes, self.nodes))
        object.__setattr__(self, "polish", bool(self.polish))
        object.__setattr__(self, "allow_unconverged", bool(self.allow_unconverged))


class BVPProblem:
    """The BVP of one design in :func:`scipy.integrate.solve_bvp`'s form.

    The state is ``y = [eta; eta_dot]`` (shape (2n,), absolute link angles and
    rates); the unknown parameters ``p`` are the free coefficients of ``series``.

    Parameters
    ----------
    robot : CartPendulum
        Model of the internal dynamics.
    series : CartSeries
        Cart-acceleration series ``u(t, p)``.
    ya, yb : ndarray, shape (2n,)
        Boundary states at ``t = 0`` and ``t = series.duration``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.

    Notes
    -----
    :meth:`fun` / :meth:`fun_jac` / :meth:`bc` / :meth:`bc_jac` take mesh arrays
    (``t`` (m,), ``y`` (2n, m)); :meth:`rhs` and :meth:`flow` integrate one trajectory
    for fixed ``p``.  The Jacobians are analytic (Pinocchio's ABA derivatives through
    :meth:`tripend_pin.kernels.Kernels.link_accelerations`).
    """

    def __init__(self, robot: CartPendulum, series: CartSeries, ya: np.ndarray, yb: np.ndarray) -> None:
        check_robot(robot)
        self.robot, self.series, self.ya, self.yb = robot, series, ya, yb
        self.n = robot.n_links
        self.engine = engine_for(robot)  # the compiled chain, or None (Pinocchio through scipy)
        self._kernels: Kernels | None = None

    @property
    def kernels(self) -> Kernels:
        """This problem's own Pinocchio workspace (built on first use: the compiled engine needs none)."""
        if self._kernels is None:
            self._kernels = self.robot.kernels()
        return self._kernels

    def fun(self, t: np.ndarray, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Right-hand side ``dy/dt = [eta_dot; eta'']`` at the mesh nodes (eq. 2.9).

        Parameters
        ----------
        t : ndarray, shape (m,)
            Mesh times [s].
        y : ndarray, shape (2n, m)
            Link states at the nodes.
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        ndarray, shape (2n, m)
            ``dy/dt`` at the nodes.
        """
        u = self.series.evaluate(t, p, 2)
        acc, _, _ = _node_terms(self, y, u, False)
        return np.vstack([y[self.n:], acc])

    def fun_jac(self, t: np.ndarray, y: np.ndarray, p: np.ndarray):
        """Analytic Jacobians of :meth:`fun` in ``y`` and ``p``.

        Parameters
        ----------
        t : ndarray, shape (m,)
            Mesh times [s].
        y : ndarray, shape (2n, m)
            Link states at the nodes.
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        df_dy : ndarray, shape (2n, 2n, m)
            ``d fun / d y`` at each node.
        df_dp : ndarray, shape (2n, k, m)
            ``d fun / d p`` at each node.
        """
        n, m, k = self.n, y.shape[1], len(p)
        u = self.series.evaluate(t, p, 2)
        _, dy, du = _node_terms(self, y, u, True)
        df_dy = np.zeros((2 * n, 2 * n, m))
        df_dy[:n, n:, :] = np.eye(n)[:, :, None]
        df_dy[n:] = dy
        G = self.series.acceleration_jacobian(t)  # (m, k)
        df_dp = np.zeros((2 * n, k, m))
        df_dp[n:] = du[:, None, :] * G.T[None, :, :]
        return df_dy, df_dp

    def bc(self, ya: np.ndarray, yb: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Boundary residuals ``[ya - self.ya; yb - self.yb]``.

        Parameters
        ----------
        ya, yb : ndarray, shape (2n,)
            Link states at ``t = 0`` and ``t = T``.
        p : ndarray, shape (k,)
            Free series parameters (unused: the cart's conditions hold by construction).

        Returns
        -------
        ndarray, shape (4n,)
            The residuals.
        """
        return np.concatenate([ya - self.ya, yb - self.yb])

    def bc_jac(self, ya: np.ndarray, yb: np.ndarray, p: np.ndarray):
        """Jacobians of :meth:`bc` (constant).

        Parameters
        ----------
        ya, yb : ndarray, shape (2n,)
            Link states at ``t = 0`` and ``t = T``.
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        dbc_dya, dbc_dyb : ndarray, shape (4n, 2n)
            ``[I; 0]`` and ``[0; I]``.
        dbc_dp : ndarray, shape (4n, k)
            Zero.
        """
        N = 2 * self.n
        I, Z = np.eye(N), np.zeros((N, N))
        return np.vstack([I, Z]), np.vstack([Z, I]), np.zeros((2 * N, len(p)))

    # ---- scalar right-hand sides for the integrators (one point per call)
    def rhs(self, p: np.ndarray):
        """``(t, y) -> dy/dt`` for fixed ``p`` (y of shape (2n,)), for :func:`scipy.integrate.solve_ivp`.

        Parameters
        ----------
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        callable
            ``f(t, y)`` returning ``dy/dt``, shape (2n,).
        """
        w, a, _, sine = self.series.acceleration_kernel(p)
        link_acc, n = self.kernels.link_acceleration, self.n
        trig = np.sin if sine else np.cos

        def f(t: float, y: np.ndarray) -> np.ndarray:
            return np.concatenate((y[n:], link_acc(y[:n], y[n:], float(a.dot(trig(w * t))))))

        return f

    def trajectory(self, t0: float, t1: float, y0: np.ndarray, p: np.ndarray, rtol: float = 1e-12,
                   t_eval: np.ndarray | None = None, blowup: float = 0.0) -> tuple[np.ndarray, bool]:
        """Link states from ``y0`` at ``t0`` towards ``t1`` (DOP853, rtol = atol).

        Parameters
        ----------
        t0, t1 : float
            Start and end times [s] (``t1 < t0`` integrates backwards).
        y0 : ndarray, shape (2n,)
            Link state at ``t0``.
        p : ndarray, shape (k,)
            Free series parameters.
        rtol : float, optional
            Relative and absolute tolerance (default 1e-12).
        t_eval : ndarray, shape (M,), optional
            Output times, ordered from ``t0`` to ``t1`` (default: ``t1`` alone).
        blowup : float, optional
            Stop when ``max |y|`` exceeds it (0: never); the states returned end there.

        Returns
        -------
        y : ndarray, shape (2n, M')
            States at the output times reached (``M' <= M``; the last column is where the
            integration stopped when ``t_eval`` is None).
        success : bool
            The integration reached ``t1``.
        """
        if self.engine is not None:
            res = self.engine.integrate(self.series.acceleration_input(p), (t0, t1), y0, "links", rtol=rtol,
                                        t_eval=t_eval, blowup=blowup)
            return (res.y if t_eval is not None else res.y_end[:, None]), res.success
        events = None
        if blowup > 0:
            def blown_up(t: float, y: np.ndarray) -> float:
                return blowup - float(np.max(np.abs(y)))

            blown_up.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads the event's attributes
            events = blown_up
        sol = solve_ivp(self.rhs(p), (t0, t1), y0, method="DOP853", rtol=rtol, atol=rtol, t_eval=t_eval,
                        events=events)
        ok = bool(sol.success and sol.status == 0)
        if t_eval is None:
            return (sol.y[:, -1:] if sol.y.shape[1] else np.asarray(y0, float)[:, None] * np.nan), ok
        return sol.y, ok

    # ---- shooting with variational equations (polish)
    def flow(self, t0: float, t1: float, y0: np.ndarray, p: np.ndarray, rtol: float = 1e-12):
        """State at t1 from y0 at t0, with sensitivities d/dy0 (2n, 2n) and d/dp (2n, k).

        Parameters
        ----------
        t0, t1 : float
            Start and end times [s].
        y0 : ndarray, shape (2n,)
            Link state at ``t0``.
        p : ndarray, shape (k,)
            Free series parameters.
        rtol : float, optional
            Relative and absolute tolerance of the DOP853 integration (default 1e-12).

        Returns
        -------
        y1 : ndarray, shape (2n,)
            Link state at ``t1``.
        Phi : ndarray, shape (2n, 2n)
            ``d y1 / d y0``.
        Psi : ndarray, shape (2n, k)
            ``d y1 / d p``.

        Raises
        ------
        DesignError
            The integration failed.
        """
        N, k = 2 * self.n, len(p)
        W0 = np.zeros((N, N + k))
        W0[:, :N] = np.eye(N)
        z0 = np.concatenate([y0, W0.ravel()])
        if self.engine is not None:
            res = self.engine.integrate(self.series.acceleration_input(p, True), (t0, t1), z0, "variational", rtol=rtol)
            ok, message, z = res.success, res.message, res.y_end
        else:
            sol = solve_ivp(self._augmented(p), (t0, t1), z0, method="DOP853", rtol=rtol, atol=rtol)
            ok, message, z = sol.success, sol.message, sol.y[:, -1]
        if not ok:
            raise DesignError(f"shooting integration failed: {message}")
        W = z[N:].reshape(N, N + k)
        return z[:N], W[:, :N].copy(), W[:, N:].copy()

    def _augmented(self, p: np.ndarray):
        """Right-hand side of the state and its variational equations ``W' = F_y W + [0 | F_p]``.

        ``z = [y (N); W (N, N + k) row-major]``, ``W = [dy/dy0 | dy/dp]``.
        """
        w, a, G, sine = self.series.acceleration_kernel(p)
        link_jac, n, N, k = self.kernels.link_jacobian, self.n, 2 * self.n, len(p)
        trig = np.sin if sine else np.cos

        def f(t: float, z: np.ndarray) -> np.ndarray:
            s = trig(w * t)
            J, acc, du = link_jac(z[:n], z[n:N], float(a.dot(s)))
            W = z[N:].reshape(N, N + k)
            dW = np.empty((N, N + k))
            dW[:n] = W[n:]
            dW[n:] = J.dot(W)
            dW[n:, N:] += np.outer(du, s.dot(G))
            out = np.empty(z.size)
            out[:n] = z[n:N]
            out[n:N] = acc
            out[N:] = dW.ravel()
            return out

        return f
