"""Cascaded EIC controller (report section 3.2, Han & Yi arXiv:2309.16805), for n links.

Level ``i`` (0 .. n) drives its actuated coordinate ``q_i`` (``q_0 = x_c``,
``q_i = theta_i``) with the virtual acceleration

    w_0 = xdd_d + kd_0 (xd_d - x_c') + kp_0 (x_d - x_c)                  (eq. 3.27)
    w_i = rdd_i + kd_i (rd_i - q_i') + kp_i (r_i - q_i),   i >= 1         (eqs. 3.29, 3.31)

where the target ``r_i`` of ``q_i`` is the first unactuated coordinate of the
BEM of level ``i-1`` solved for ``w_{i-1}`` (eq. 3.24, :mod:`.bem`).  The top link
is fully actuated (level ``n``), and the cart force that gives it the
acceleration ``w_n`` (eq. 3.30) is the control: the bottom-up recursion of eqs.
3.32-3.39 returns this same force (each ``u_i^int`` equals ``u_n^int`` once the
higher accelerations are the commanded ones), so it is computed directly from
``M`` and ``h``.  With ``bem_rates=False`` the BEM rates are zero (the report's
simplification); with ``bem_rates=True`` ``rd_i`` is the implicit-function-theorem
rate of the BEM (:meth:`.BEMSolver.rate`) with the lower coordinates moving as
the BEM says and ``dw/dt = 0``; ``rdd_i = 0`` in both cases.

Gains: near upright the whole cascade is a linear state feedback ``tau = -K x``
whose entries on ``(q_j, q_j')`` are affine in ``(kp_j, kd_j)`` once the gains of
the higher levels are fixed, with the common slope ``-d tau / d w_j``.
:func:`tune_gains` uses this triangular structure to realise any stabilising
``K`` exactly; docs/ceic.md explains why a search over positive PD gains fails.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from .._validate import as_scalar, as_vector, fast_number, fast_vector, positive
from ..errors import ArgumentError, ControlError, NonFiniteError, ShapeError
from ..model import CartPendulum, check_robot
from ..native import CascadeKernels, engine_for
from .bem import BEMSolver
from .ceic_settings import DEFAULT_GAINS, CEICGains, Reference, bundled_urdf_hash, default_reference, zero_reference

__all__ = ["CEIC", "CEICGains", "CEICStep", "CEICTrace", "GainTuning", "DEFAULT_GAINS", "default_reference",
           "linearize_closed_loop", "tune_gains"]

@dataclass(frozen=True)
class CEICStep:
    """Everything one evaluation of the cascade computes.

    Attributes
    ----------
    tau : float
        Cart force [N].
    w : ndarray, shape (nq,)
        Virtual accelerations of the levels (``w[0]`` cart, ``w[i]`` link ``i``).
    targets : ndarray, shape (nq,)
        ``targets[0] = x_d``; ``targets[i]`` the BEM target ``r_i`` of ``theta_i``.
    target_rates : ndarray, shape (nq,)
        ``xd_d`` and the BEM rates used (zeros when ``bem_rates`` is False).
    bem : ndarray, shape (n_links, n_links)
        Row ``i``: the full BEM of level ``i`` for ``theta_{i+1} .. theta_n`` (upper triangle, NaN below).
    """

    tau: float
    w: np.ndarray
    targets: np.ndarray
    target_rates: np.ndarray
    bem: np.ndarray


@dataclass(frozen=True)
class CEICTrace:
    """:class:`CEICStep` quantities stacked along a trajectory of N samples.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    tau : ndarray, shape (N,)
        Cart force [N].
    w, targets, target_rates : ndarray, shape (N, nq)
        Virtual accelerations, targets and target rates of the levels (as in :class:`CEICStep`).
    bem : ndarray, shape (N, n_links, n_links)
        Full BEM of every level (as in :class:`CEICStep`).
    """

    t: np.ndarray
    tau: np.ndarray
    w: np.ndarray
    targets: np.ndarray
    target_rates: np.ndarray
    bem: np.ndarray

    def bem_errors(self, X: np.ndarray) -> np.ndarray:
        """``theta_i - r_i`` (joint minus its BEM target) for the states ``X`` (N, nx), shape (N, n_links).

        Parameters
        ----------
        X : array_like, shape (N, nx)
            States ``[q; v]`` at the trace's samples (absolute angles).

        Returns
        -------
        ndarray, shape (N, n_links)
            Link angle minus its BEM target [rad].
        """
        n = self.targets.shape[1] - 1
        return np.asarray(X, dtype=float)[:, 1:n + 1] - self.targets[:, 1:]


class CEIC:
    """Cascaded EIC controller: the cart tracks ``reference`` while every link balances.

    Parameters
    ----------
    robot : CartPendulum
        The controller's model (may differ from the simulated plant).
    reference : callable, optional
        ``t -> (x_d, xd_d, xdd_d)`` [m, m/s, m/s^2]; default :func:`default_reference`.
    gains : CEICGains, optional
        Default: :data:`DEFAULT_GAINS` for the bundled robot without BEM rates, else
        ``tune_gains(robot, bem_rates=bem_rates).gains`` (a tuning of its own, about 30 ms).
    bem_rates : bool, optional
        Use the implicit-function-theorem BEM rates (True) or zero (False, the report; default).
    bem_tol : float, optional
        BEM residual tolerance [N, N m] (default 1e-10).

    Attributes
    ----------
    robot : CartPendulum
        The controller's model.
    reference : callable
        The cart reference in use.
    gains : CEICGains
        The level gains in use.
    solver : BEMSolver
        The controller's own BEM solver (warm-started).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, ``reference`` is not callable, ``gains``
        is not a :class:`CEICGains` or has another number of levels than ``n_links + 1``.
        Later, from :meth:`force` and the other evaluations: ``reference(t)`` does not
        return three numbers (:class:`NonFiniteError` if one is NaN or inf).
    ParameterError
        ``bem_tol`` not > 0.
    ControlError
        At run time, when a BEM has no solution near the present state.

    Notes
    -----
    The BEM solver is warm-started from the previous call: use one controller
    per simulation (or :meth:`reset`).

    Examples
    --------
    >>> from tripend_pin import CartPendulum
    >>> ctl = CEIC(CartPendulum.default(), reference=lambda t: (0.0, 0.0, 0.0))
    >>> abs(ctl.force(0.0, np.zeros(8))) < 1e-9
    True
    """

    def __init__(self, robot: CartPendulum, reference: Reference | None = None, gains: CEICGains | None = None,
                 *, bem_rates: bool = False, bem_tol: float = 1e-10) -> None:
        check_robot(robot)
        self.robot = robot
        bem_tol = positive("bem_tol", bem_tol)
        if reference is not None and not callable(reference):
            raise ArgumentError(f"reference must be callable t -> (x_d, xd_d, xdd_d), got {type(reference).__name__}")
        self.reference: Reference = default_reference if reference is None else reference
        if gains is None:
            # the shipped gains were tuned for the bundled robot without BEM rates; any other robot (or the
            # BEM-rate variant) gets its own tuning, so that the upright closed loop is always stable
            shipped = not bem_rates and robot.urdf_hash == bundled_urdf_hash()
            gains = DEFAULT_GAINS if shipped else tune_gains(robot, bem_rates=bem_rates).gains
        if not isinstance(gains, CEICGains):
            raise ArgumentError(f"gains must be a CEICGains, got {type(gains).__name__}")
        if gains.n_levels != robot.nq:
            raise ArgumentError(f"gains have {gains.n_levels} levels, the robot needs n_links + 1 = {robot.nq}")
        self.gains = gains
        self.bem_rates = bool(bem_rates)
        self.solver = BEMSolver(robot, tol=bem_tol)
        self.kernels = robot.kernels()  # this controller's own workspace
        self._kp = list(gains.kp)
        self._kd = list(gains.kd)
        self._T_top = robot.maps.T[-1].copy()
        engine = engine_for(robot)
        self._native = None if engine is None else CascadeKernels(engine)  # the compiled top level

    def reset(self) -> None:
        """Forget the BEM warm starts (call before a new simulation)."""
        self.solver.reset()

    def reference_state(self, t: float) -> np.ndarray:
        """Reference state ``x*(t) = [x_d, 0, .., xd_d, 0, ..]``, shape (nx,) (links upright).

        Parameters
        ----------
        t : float
            Controller time [s].

        Returns
        -------
        ndarray, shape (nx,)
            ``x*(t)``.

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        ArgumentError, NonFiniteError
            ``reference(t)`` does not return three finite numbers.
        """
        ref = self._reference(as_scalar("t", t))
        xs = np.zeros(self.robot.nx)
        xs[0], xs[self.robot.nq] = ref[0], ref[1]
        return xs

    def reference_states(self, ts: Sequence[float] | np.ndarray) -> np.ndarray:
        """:meth:`reference_state` at many times, shape (M, nx).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Controller times [s] (a scalar gives M = 1).

        Returns
        -------
        ndarray, shape (M, nx)

        Raises
        ------
        ShapeError, NonFiniteError
            ``ts`` not finite numbers.
        ArgumentError, NonFiniteError
            ``reference(t)`` does not return three finite numbers.
        """
        times = np.atleast_1d(np.asarray(ts, dtype=float))
        if times.ndim != 1:
            raise ShapeError(f"ts must be a scalar or of shape (M,), got shape {times.shape}")
        if not np.all(np.isfinite(times)):
            raise NonFiniteError("ts must be finite")
        nq = self.robot.nq
        out = np.zeros((times.size, self.robot.nx))
        for k, t in enumerate(times.tolist()):
            out[k, 0], out[k, nq] = self._reference(t)[:2]
        return out

    def _reference(self, t: float) -> tuple[float, float, float]:
        ref = self.reference(t)
        if type(ref) is tuple and len(ref) == 3 and all(isinstance(e, float) for e in ref) \
                and math.isfinite(ref[0] + ref[1] + ref[2]):
            return ref  # the common case, without the array checks below
        message = f"reference({t}) must return 3 finite numbers (x_d, xd_d, xdd_d), got {ref!r:.80}"
        try:
            arr = np.asarray(ref, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(message) from exc
        if arr.shape != (3,):
            raise ArgumentError(message)
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(message)
        return tuple(arr.tolist())

    def _cascade(self, t: float, x: np.ndarray, record: bool):
        """Levels 0 .. n on plain floats: ``(tau, w, r, rd, bem)``, lists except ``bem`` (None unless ``record``)."""
        nq = self.robot.nq
        q, v = x[:nq], x[nq:]
        ql, vl = q.tolist(), v.tolist()
        kp, kd = self._kp, self._kd
        xd, xd_dot, xd_ddot = self._reference(t)
        w = [0.0] * nq
        r = [0.0] * nq
        rd = [0.0] * nq
        r[0], rd[0] = xd, xd_dot
        w[0] = xd_ddot + kd[0] * (xd_dot - vl[0]) + kp[0] * (xd - ql[0])
        bem = np.full((nq - 1, nq - 1), np.nan) if record else None
        S = self.solver
        for i in range(nq - 1):
            if i == 0:
                r[1] = S.first_angle(ql, w[0])
                if bem is not None:  # (record)
                    bem[0] = S.closed_form(q, v, w[0]).q_u
            else:
                y = S.solve_stacked(i, q, v, w[i])[0]
                r[i + 1] = y[i + 1]
                if self.bem_rates:
                    a_low = np.array(y[:i] + [w[i]])
                    rd[i + 1] = float(S.stacked_rate(i, np.array(y), q, v, w[i], a_low, 0.0)[i + 1])
                if bem is not None:  # (record)
                    bem[i, i:] = y[i + 1:]
            w[i + 1] = kd[i + 1] * (rd[i + 1] - vl[i + 1]) + kp[i + 1] * (r[i + 1] - ql[i + 1])
        tau = self._top_force(x, w[-1])
        return tau, w, r, rd, bem

    def _top_force(self, x: np.ndarray, w_top: float) -> float:
        """Force giving the top link the acceleration ``w_top`` (level n, eq. 3.30).

        ``theta_n'' = a_free_n + b tau`` with the free acceleration ``a_free``
        (tau = 0) and ``b = (M^-1)_{n,0} = B^(n) / D^(n)``; the cart force maps to
        the same first component in URDF coordinates.  Compiled where the native
        engine serves the robot (the same arithmetic on the closed form).
        """
        nq = self.robot.nq
        if self._native is not None:
            a_free, b = self._native.top_response(x)
        else:
            k = self.kernels
            qr, vr = k.q_rel(x[:nq]), k.maps.Tinv.dot(x[nq:])
            a, m0, _ = k.affine_in_force(qr, vr, k.maps.friction(vr), 0.0)  # a(f) = a + f M^-1 e_0
            a_free, b = float(self._T_top.dot(a)), float(self._T_top.dot(m0))
        if abs(b) < 1e-12:
            raise ControlError(f"the cart force does not act on the top link at q = {x[:nq]} (B^(n) = {b:.3g})")
        return (w_top - a_free) / b

    def step(self, t: float, x: Sequence[float] | np.ndarray) -> CEICStep:
        """Evaluate the cascade at ``(t, x)`` and return all intermediate quantities.

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State ``[q; v]`` (report order, absolute angles).

        Returns
        -------
        CEICStep
            Force, virtual accelerations, targets, target rates and full BEM.

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``t`` or ``x``.
        ArgumentError, NonFiniteError
            ``reference(t)`` does not return three finite numbers.
        ControlError
            A BEM has no solution near the present state.
        """
        x = as_vector("x", x, self.robot.nx)
        tau, w, r, rd, bem = self._cascade(as_scalar("t", t), x, True)
        return CEICStep(tau, np.array(w), np.array(r), np.array(rd), bem)

    def trace(self, t: Sequence[float] | np.ndarray, X: Sequence[float] | np.ndarray) -> CEICTrace:
        """Re-evaluate the cascade along a recorded trajectory (e.g. a simulation result).

        Parameters
        ----------
        t : array_like, shape (N,)
            Sample times [s].
        X : array_like, shape (N, nx)
            States ``[q; v]`` at the samples (absolute angles).

        Returns
        -------
        CEICTrace
            The cascade's quantities at every sample.

        Raises
        ------
        ShapeError, NonFiniteError
            ``X`` not of shape (N, nx) or not finite, ``t`` not of shape (N,).
        ControlError
            A BEM has no solution near a sample.

        Notes
        -----
        The BEM warm starts are reset first and then follow the samples in order.
        """
        t = np.asarray(t, dtype=float)
        X = self.robot.check_states(X)
        if t.shape != (X.shape[0],):
            raise ShapeError(f"t must have shape ({X.shape[0]},) to match X, got shape {t.shape}")
        nq, N = self.robot.nq, X.shape[0]
        out = CEICTrace(t.copy(), np.empty(N), np.empty((N, nq)), np.empty((N, nq)), np.empty((N, nq)),
                        np.empty((N, nq - 1, nq - 1)))
        self.reset()
        for k in range(N):
            tau, w, r, rd, bem = self._cascade(float(t[k]), X[k], True)
            out.tau[k], out.w[k], out.targets[k], out.target_rates[k], out.bem[k] = tau, w, r, rd, bem
        self.reset()
        return out

    def force(self, t: float, x: Sequence[float] | np.ndarray) -> float:
        """Cart force [N] at time ``t`` [s] in the state ``x`` (shape (nx,)).

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State ``[q; v]`` (report order, absolute angles).

        Returns
        -------
        float
            Cart force ``tau`` [N].

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``t`` or ``x``.
        ArgumentError, NonFiniteError
            ``reference(t)`` does not return three finite numbers.
        ControlError
            A BEM has no solution near the present state.
        """
        return self._cascade(fast_number("t", t), fast_vector("x", x, self.robot.nx), False)[0]

    def acceleration(self, t: float, x: Sequence[float] | np.ndarray) -> float:
        """Cart acceleration [m/s^2] that :meth:`force` produces on the controller's model.

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State ``[q; v]`` (report order, absolute angles).

        Returns
        -------
        float
            Cart acceleration [m/s^2] (forward dynamics of the model under :meth:`force`).

        Raises
        ------
        ShapeError, NonFiniteError, ArgumentError, ControlError
            As :meth:`force`.
        """
        x = fast_vector("x", x, self.robot.nx)
        nq = self.robot.nq
        tau = self._cascade(fast_number("t", t), x, False)[0]
        return float(self.robot.forward_dynamics(x[:nq], x[nq:], tau)[0])


def linearize_closed_loop(robot: CartPendulum, gains: CEICGains, *, bem_rates: bool = False,
                          eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Linearisation of the CEIC at the upright equilibrium, from the controller itself.

    Central finite differences of ``force`` (zero reference, BEM tolerance
    1e-13) give ``K = -d tau / d x``; the plant part is Pinocchio's analytic
    :meth:`CartPendulum.linearize_force`.

    Parameters
    ----------
    robot : CartPendulum
        The controller's model.
    gains : CEICGains
        Level gains, ``n_links + 1`` levels.
    bem_rates : bool, optional
        Controller with BEM rates (default False).
    eps : float, optional
        Finite-difference step on each state coordinate (default 1e-6).

    Returns
    -------
    A_cl : ndarray, shape (nx, nx)
        Closed-loop matrix ``A - B K``.
    K : ndarray, shape (nx,)
        Equivalent state feedback ``tau = -K x`` near upright.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or ``gains`` not :class:`CEICGains` for it.
    ControlError
        A BEM has no solution at the perturbed states.
    """
    check_robot(robot)
    ctl = CEIC(robot, zero_reference, gains, bem_rates=bem_rates, bem_tol=1e-13)
    nx = robot.nx
    K = np.empty(nx)
    for j in range(nx):
        e = np.zeros(nx)
        e[j] = eps
        K[j] = -(ctl.force(0.0, e) - ctl.force(0.0, -e)) / (2.0 * eps)
    A, B = robot.linearize_force(robot.upright_state(), 0.0)
    return A - B @ K[None, :], K


@dataclass(frozen=True)
class GainTuning:
    """Result of :func:`tune_gains`.

    Attributes
    ----------
    gains : CEICGains
        The tuned level gains.
    eigenvalues : ndarray, shape (nx,), complex
        Closed-loop eigenvalues at upright, from :func:`linearize_closed_loop` (sorted by real part).
    margin : float
        ``-max Re(eigenvalues)`` [1/s] (positive = asymptotically stable).
    K_target : ndarray, shape (nx,)
        The LQR feedback the cascade was made to realise.
    K : ndarray, shape (nx,)
        The feedback the cascade realises (equal to ``K_target`` up to finite-difference error).
    """

    gains: CEICGains
    eigenvalues: np.ndarray
    margin: float
    K_target: np.ndarray
    K: np.ndarray


def tune_gains(robot: CartPendulum, *, q_weight: float = 1.0, v_weight: float = 1.0, r_weight: float = 1.0,
               alpha: float = 1.0, bem_rates: bool = False) -> GainTuning:
    """Choose the level gains so that the cascade equals an LQR design at upright.

    1. ``K_target``: LQR for the force-input linearisation at upright with
       ``Q = diag(q_weight * 1_nq, v_weight * 1_nq)``, ``R = r_weight`` and a prescribed
       degree of stability ``alpha`` (Riccati equation of ``A + alpha I``), so every
       closed-loop eigenvalue has real part ``<= -alpha``.
    2. From the top level down, ``(kp_j, kd_j)`` solve the two affine equations
       ``K_cascade[q_j] = K_target[q_j]``, ``K_cascade[q_j'] = K_target[q_j']``
       (slopes and offsets from two finite-difference linearisations of the controller).
    3. The eigenvalues are recomputed from the finished controller.

    Parameters
    ----------
    robot : CartPendulum
        The controller's model.
    q_weight : float, optional
        LQR weight of every position coordinate, >= 0 (default 1).
    v_weight : float, optional
        LQR weight of every velocity coordinate, >= 0 (default 1).
    r_weight : float, optional
        LQR weight of the cart force, > 0 (default 1).
    alpha : float, optional
        Prescribed degree of stability [1/s], >= 0 (default 1).
    bem_rates : bool, optional
        Tune the controller with BEM rates (default False).

    Returns
    -------
    GainTuning
        Gains, closed-loop eigenvalues, stability margin and the target and
        realised feedbacks.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ParameterError
        ``q_weight``, ``v_weight`` or ``alpha`` negative, or ``r_weight`` not > 0
        (:class:`ShapeError` / :class:`NonFiniteError` if not a finite number).
    ControlError
        If the Riccati equation fails, a level has no authority (zero slope) or
        the tuned cascade is not stable.
    """
    check_robot(robot)
    q_weight = positive("q_weight", q_weight, strict=False)
    v_weight = positive("v_weight", v_weight, strict=False)
    r_weight = positive("r_weight", r_weight)
    alpha = positive("alpha", alpha, strict=False)
    nq, nx = robot.nq, robot.nx
    A, B = robot.linearize_force(robot.upright_state(), 0.0)
    Q = np.diag(np.r_[np.full(nq, q_weight), np.full(nq, v_weight)])
    R = np.array([[r_weight]])
    try:
        P = linalg.solve_continuous_are(A + alpha * np.eye(nx), B, Q, R)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ControlError(f"LQR design for the CEIC gains failed: {exc}") from exc
    K_target = np.linalg.solve(R, B.T @ P).ravel()
    kp = np.zeros(nq)
    kd = np.zeros(nq)
    for j in range(nq - 1, -1, -1):
        kp[j] = kd[j] = 0.0
        _, K0 = linearize_closed_loop(robot, CEICGains(tuple(kp), tuple(kd)), bem_rates=bem_rates)
        kp[j] = kd[j] = 1.0
        _, K1 = linearize_closed_loop(robot, CEICGains(tuple(kp), tuple(kd)), bem_rates=bem_rates)
        sp, sd = K1[j] - K0[j], K1[nq + j] - K0[nq + j]
        if abs(sp) < 1e-9 or abs(sd) < 1e-9:
            raise ControlError(f"cascade level {j} has no authority on its coordinate (slope {sp:.3g}, {sd:.3g})")
        kp[j] = (K_target[j] - K0[j]) / sp
        kd[j] = (K_target[nq + j] - K0[nq + j]) / sd
    gains = CEICGains(tuple(kp), tuple(kd))
    A_cl, K = linearize_closed_loop(robot, gains, bem_rates=bem_rates)
    ev = np.linalg.eigvals(A_cl)
    ev = ev[np.argsort(ev.real)]
    margin = float(-np.max(ev.real))
    if margin <= 0.0:
        raise ControlError(f"tuned CEIC is not stable at upright: max Re(eig) = {-margin:.3g}")
    return GainTuning(gains, ev, margin, K_target, K)
