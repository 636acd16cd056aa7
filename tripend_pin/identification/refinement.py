"""Output-error refinement of an equation-error fit over windows of a clamped-cart record (:func:`refine`).

The equation-error fit (:func:`~tripend_pin.identification.fit_record`) weighs the link rows'
residuals, not what a model is for: predicting the motion.  The refinement minimises the
simulation error instead, by multiple shooting: the fitted pieces are cut into windows of
``window`` seconds, short enough that a chaotic free swing stays near the measurement, and

    minimise  sum_w sum_k | theta_measured(t_k) - theta(t_k; x0_w, pi) |^2

over the base parameters ``pi`` (the anchor's first moment held by the scale convention) and
every window's start state ``x0_w`` (free variables, started from the smoothed angles and rates).
The model along a window is integrated by RK4 at ``step`` samples together with its variational
equations: ``dS/dt = A S + [0 | B]``, ``A`` the analytic Jacobian of the link accelerations
(:meth:`~tripend_pin.kernels.Kernels.link_jacobian`: Pinocchio's ABA derivatives, the Coulomb
friction's ``tanh`` derivative included) and ``B = -L M_ll^-1 Phi`` the derivative of the link
accelerations in ``pi`` (``Phi`` the link rows of Pinocchio's joint-torque regressor in the base
columns with the friction columns: the link accelerations satisfy ``Phi(q, v, a) pi = 0``).
Levenberg-Marquardt steps on the normal equations with the start states eliminated window by
window (Schur complement), each step's cost simulated first without the sensitivities, until the
cost decreases by less than ``tol`` (relative).  The result
is a :class:`~tripend_pin.identification.BaseFit` whose metric is the reduced normal matrix over
the residual variance, so :meth:`~tripend_pin.identification.BaseFit.physical` gives the
physically consistent set nearest to it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.signal import savgol_filter

from .._validate import as_count, positive
from ..errors import ArgumentError, IdentificationError, ParameterError
from ..model import CartPendulum, check_robot
from ..parameters import COULOMB_SMOOTHING
from ..records import Record
from .regressors import base_columns
from .solver import BaseFit

__all__ = ["RefinementSettings", "refine", "window_sensitivities"]


@dataclasses.dataclass(frozen=True)
class RefinementSettings:
    """Settings of :func:`refine`.

    Attributes
    ----------
    window : float
        Length of a shooting window [s] (short enough for a chaotic free swing).
    step : int
        RK4 step in samples (the simulation is compared at every ``step``-th sample).
    max_iterations : int
        Levenberg-Marquardt iterations at most.
    tol : float
        Relative decrease of the cost below which the iterations stop.
    velocity_window : float
        Savitzky-Golay window [s] of the start states' initial guesses (degree 4).
    """

    window: float = 0.6
    step: int = 2
    max_iterations: int = 6
    tol: float = 1e-4
    velocity_window: float = 0.05

    def check(self) -> RefinementSettings:
        """Check the values.

        Returns
        -------
        RefinementSettings
            ``self``.

        Raises
        ------
        ParameterError
            A non-positive window, tolerance or velocity window, a step or iteration count below 1.
        """
        positive("window", self.window)
        positive("tol", self.tol)
        positive("velocity_window", self.velocity_window)
        as_count("step", self.step, 1)
        as_count("max_iterations", self.max_iterations, 1)
        return self


def _model(robot: CartPendulum, base: np.ndarray, masses: np.ndarray, anchor: int, a_anchor: float) -> CartPendulum:
    """The robot whose link dynamics are the base parameters ``[h, I, d(, c)]`` under the convention."""
    n, p = robot.n_links, robot.parameters
    l = np.asarray(p.l)
    M_up = np.concatenate([np.cumsum(masses[::-1])[::-1][1:], [0.0]])
    a = (base[:n] - l * M_up) / masses
    a[anchor] = a_anchor
    J = base[n:2 * n] - l * l * M_up - masses * a * a
    c = base[3 * n:] if base.size > 3 * n else np.zeros(n)
    return CartPendulum.from_parameters(p.replace(m=tuple(masses), a=tuple(a), J=tuple(J), d=tuple(base[2 * n:3 * n]),
                                                  c=tuple(c)))


def window_sensitivities(model: CartPendulum, x0: np.ndarray, steps: int, h: float,
                         coulomb: bool, sensitivities: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """A clamped-cart free swing of ``model`` by RK4 and its sensitivities to the start state and the base parameters.

    Parameters
    ----------
    model : CartPendulum
        The model (its link dynamics are its base parameters).
    x0 : ndarray, shape (2 n,)
        Start state ``[theta, theta_dot]`` (absolute link angles and rates).
    steps : int
        RK4 steps.
    h : float
        Step [s].
    coulomb : bool
        The base parameters include the Coulomb friction (``[h, I, d, c]``, else ``[h, I, d]``).
    sensitivities : bool, optional
        Integrate the variational equations too (else ``S`` is None).

    Returns
    -------
    X : ndarray, shape (steps + 1, 2 n)
        The states at ``0, h, ..., steps h``.
    S : ndarray, shape (steps + 1, 2 n, 2 n + p) or None
        ``d X / d [x0, pi]`` (``p = 3 n`` or ``4 n``), from the variational equations.

    Raises
    ------
    ArgumentError
        ``model`` not a robot.
    """
    check_robot(model, "model")
    n, mp = model.n_links, model.maps
    k, data = model.kernels(), model.model.createData()
    cols = base_columns(n)
    L, Linv = mp.L, np.linalg.inv(mp.L)
    q_off = mp.phi[1:]
    eye = np.eye(n)

    def rates(x: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        eta, ed = x[:n], x[n:]
        J, acc, _ = k.link_jacobian(eta, ed, 0.0)
        qr, vr, ar = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
        qr[1:], vr[1:], ar[1:] = Linv.dot(eta - q_off), Linv.dot(ed), Linv.dot(acc)
        fr = [vr[1:, None] * eye] + ([np.tanh(vr[1:, None] / COULOMB_SMOOTHING) * eye] if coulomb else [])
        Phi = np.concatenate([pin.computeJointTorqueRegressor(model.model, data, qr, vr, ar)[1:, cols], *fr], axis=1)
        B = -L.dot(np.linalg.solve(pin.crba(model.model, data, qr)[1:, 1:], Phi))
        dS = np.empty_like(S)
        dS[:n] = S[n:]
        J.dot(S, dS[n:])
        dS[n:, 2 * n:] += B
        return np.concatenate([ed, acc]), dS

    X = np.empty((steps + 1, 2 * n))
    x = np.asarray(x0, float).copy()
    X[0] = x
    if not sensitivities:
        def f(z: np.ndarray) -> np.ndarray:
            return np.concatenate([z[n:], k.link_acceleration(z[:n], z[n:], 0.0)])

        for i in range(steps):
            k1 = f(x)
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            k4 = f(x + h * k3)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            X[i + 1] = x
        return X, None
    p = (4 if coulomb else 3) * n
    SS = np.empty((steps + 1, 2 * n, 2 * n + p))
    S = np.zeros((2 * n, 2 * n + p))
    S[:, :2 * n] = np.eye(2 * n)
    SS[0] = S
    for i in range(steps):
        k1, K1 = rates(x, S)
        k2, K2 = rates(x + 0.5 * h * k1, S + 0.5 * h * K1)
        k3, K3 = rates(x + 0.5 * h * k2, S + 0.5 * h * K2)
        k4, K4 = rates(x + h * k3, S + h * K3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        S = S + h / 6.0 * (K1 + 2.0 * K2 + 2.0 * K3 + K4)
        X[i + 1], SS[i + 1] = x, S
    return X, SS


def _windows(record: Record, s: RefinementSettings) -> list[tuple[np.ndarray, np.ndarray, float, int]]:
    """``(measured angles at the compared samples, start-state guess, step [s], steps)`` per window."""
    out = []
    for piece in record.fit_pieces:
        h = piece.duration / (piece.samples - 1)
        win = max(int(round(s.velocity_window / h)) | 1, 7)
        if piece.samples < 3 * win:
            continue
        Q = savgol_filter(piece.q[:, 1:], win, 4, axis=0)
        V = piece.v[:, 1:] if piece.v is not None else savgol_filter(piece.q[:, 1:], win, 4, deriv=1, delta=h,
                                                                     axis=0)
        m = max(int(round(s.window / h)) // s.step, 1) * s.step
        for k0 in range(win, piece.samples - m - win, m):
            out.append((piece.q[k0:k0 + m + 1:s.step, 1:], np.concatenate([Q[k0], V[k0]]), h * s.step, m // s.step))
    return out


def refine(robot: CartPendulum, record: Record, fit: BaseFit, settings: RefinementSettings | None = None) -> BaseFit:
    """Refine an equation-error fit by the simulation error over windows of a clamped-cart record (module docstring).

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot of ``fit`` (lengths, link count).
    record : tripend_pin.records.Record
        A clamped-cart record; its fitted (not held-out) pieces are used.
    fit : BaseFit
        The equation-error fit (:func:`~tripend_pin.identification.fit_record`); the refinement
        starts from its consistent estimate (:meth:`BaseFit.physical`), its settings give the
        convention (masses, anchor) and the friction model (its columns).
    settings : RefinementSettings, optional

    Returns
    -------
    BaseFit
        The refined base parameters (``residual``, ``condition``, ``samples`` those of ``fit``),
        the reduced normal matrix over the residual variance as ``information``.

    Raises
    ------
    ArgumentError
        ``robot`` not a robot, ``record`` not a Record, ``fit`` not a BaseFit, bad settings.
    IdentificationError
        A record whose cart is not clamped, or no window fits in its pieces.
    """
    check_robot(robot)
    s = (RefinementSettings() if settings is None else settings)
    if not isinstance(s, RefinementSettings):
        raise ArgumentError(f"settings must be a RefinementSettings, got {type(s).__name__}")
    s.check()
    if not isinstance(record, Record):
        raise ArgumentError(f"record must be a tripend_pin.records.Record, got {type(record).__name__}")
    if not isinstance(fit, BaseFit):
        raise ArgumentError(f"fit must be a BaseFit, got {type(fit).__name__}")
    if not record.clamped:
        raise IdentificationError("the output-error refinement needs a clamped-cart record (free swings)")
    masses, anchor, a_anchor = fit.settings.resolve(robot)
    n = robot.n_links
    h_anchor = float(masses[anchor] * a_anchor + robot.parameters.l[anchor] * masses[anchor + 1:].sum())
    theta = fit.physical().base  # the consistent estimate (the unconstrained one may be no model)
    coulomb = theta.size > 3 * n
    wins = _windows(record, s)
    if not wins:
        raise IdentificationError(f"no window of {s.window:g} s fits in the record's pieces")
    free = np.array([c for c in range(theta.size) if c != anchor])
    X0 = [w[1] for w in wins]

    def run(th: np.ndarray, starts: list[np.ndarray], sens: bool) -> list[tuple[np.ndarray, Any]] | None:
        try:
            model = _model(robot, th, masses, anchor, a_anchor)
        except ParameterError:
            return None  # a step out of the physical set: rejected
        out = []
        for (y, _, h, steps), x0 in zip(wins, starts):
            X, S = window_sensitivities(model, x0, steps, h, coulomb, sens)
            out.append((y - X[:, :n], S))
        return out

    def cost(res: list[tuple[np.ndarray, Any]]) -> float:
        return float(sum(np.sum(r * r) for r, _ in res))

    res = run(theta, X0, True)
    if res is None:  # a consistent estimate on a bound (J at its floor) that Parameters refuses
        raise IdentificationError("the equation-error estimate is not a physical model to refine")
    lam, c0 = 1e-3, cost(res)
    for _ in range(s.max_iterations):
        Hr, gr, blocks = _reduced_normal_equations(res, free, n, lam)
        dt = np.linalg.solve(Hr + lam * np.diag(np.diag(Hr)), gr)
        th_new = theta.copy()
        th_new[free] += dt
        X_new = [x + Hi @ (gx - Hxt @ dt) for x, (Hi, Hxt, gx) in zip(X0, blocks)]
        trial = run(th_new, X_new, False)  # the cost of the step first, without the sensitivities
        c_new = np.inf if trial is None else cost(trial)
        if c_new < c0:
            done = c0 - c_new < s.tol * c0
            theta, X0, c0, lam = th_new, X_new, c_new, max(lam / 10.0, 1e-8)
            if done:  # converged: the last linearisation's normal matrix stands for the covariance
                break
            res_s = run(theta, X0, True)
            assert res_s is not None
            res = res_s
        else:
            lam *= 10.0
    Hr, _, _ = _reduced_normal_equations(res, free, n, 0.0)
    dof = sum(r.size for r, _ in res) - free.size - 2 * n * len(wins)
    sigma2 = c0 / max(dof, 1)
    info, cov = np.zeros((theta.size,) * 2), np.zeros((theta.size,) * 2)
    info[np.ix_(free, free)] = Hr / sigma2
    cov[np.ix_(free, free)] = np.linalg.inv(Hr) * sigma2
    return dataclasses.replace(fit, shape=theta / h_anchor, shape_cov=cov / h_anchor**2,
                               information=info * h_anchor**2)


_Block = tuple[np.ndarray, np.ndarray, np.ndarray]


def _reduced_normal_equations(res: list[tuple[np.ndarray, np.ndarray]], free: np.ndarray, n: int,
                              lam: float) -> tuple[np.ndarray, np.ndarray, list[_Block]]:
    """Gauss-Newton normal equations in the free base parameters with each window's start state eliminated."""
    p = free.size
    Hr, gr = np.zeros((p, p)), np.zeros(p)
    blocks: list[_Block] = []
    for r, S in res:
        Jx = S[:, :n, :2 * n].reshape(-1, 2 * n)
        Jt = S[:, :n, 2 * n:][:, :, free].reshape(-1, p)
        rr = r.reshape(-1)
        Hxx = Jx.T @ Jx
        Hxx += lam * np.diag(np.diag(Hxx)) + 1e-14 * np.trace(Hxx) * np.eye(2 * n)
        Hi = np.linalg.inv(Hxx)
        Hxt, gx = Jx.T @ Jt, Jx.T @ rr
        Hr += Jt.T @ Jt - Hxt.T @ Hi @ Hxt
        gr += Jt.T @ rr - Hxt.T @ Hi @ gx
        blocks.append((Hi, Hxt, gx))
    return Hr, gr, blocks
