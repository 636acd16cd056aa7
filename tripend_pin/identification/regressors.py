"""Link rows of the equations of motion in the base parameters, from Pinocchio's regressors.

Two forms of the same equations (the link rows of the generated model, relative joint
coordinates, joint torques = joint friction ``-d v``), both linear in the base parameters
``[h_1..h_n, I_1..I_n]`` of :mod:`tripend_pin.identification` plus the friction ``d``:

* the **acceleration form** ``Y(q, v, a) pi + d v = 0`` (:func:`acceleration_rows`), with
  ``Y`` = ``pin.computeJointTorqueRegressor``; it needs the second derivatives of the
  measured angles;
* the **momentum form** (Lagrange's equations as written, :func:`momentum_signals`)

      d/dt [P(q, v) pi] + E(q, v) pi + d v = 0,
      P pi = M(q) v  (the generalised momenta),   E pi = g(q) - dT/dq (q, v),

  with ``P`` the torque regressor of a gravity-free copy of the model at zero velocity
  and acceleration ``v``, ``g`` the torque regressor at rest, and ``dT/dq = (d/ds M(q + s v) v)
  - C(q, v) v`` (a central difference of ``P`` along ``v`` minus the velocity torque
  regressor; relative error ~4e-8).  Convolving
  both sides with one smooth kernel ``F`` (:func:`smoothing_kernel`) moves the time
  derivative onto the kernel, ``(F' * P) pi + (F * E) pi + d (F' * q) = 0`` (the friction
  term is ``F * v = F' * q``): the equation holds exactly for any ``F``, so the kernel can
  be as narrow in frequency as the noise demands without biasing the estimate, and only
  first derivatives of the measured angles are needed (the standard "filter both sides
  identically" of identification practice).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from scipy.signal import oaconvolve

from .._validate import positive
from ..errors import ArgumentError
from ..model import CartPendulum, check_robot
from ..native.batch import momentum_regressors

__all__ = ["base_columns", "acceleration_rows", "momentum_signals", "smoothing_kernel", "convolve_rows"]

#: Largest angle step [rad] of the central difference along v: truncation ~4e-8 relative, and the rounding of
#: ``q +- eps v`` (one ulp of ``q`` over the step, ~1e-12) leaves the rows smooth in the last digits of ``q``.
_FD_STEP = 5e-4


def base_columns(n_links: int) -> np.ndarray:
    """Columns of Pinocchio's dynamic parameters that hold the base parameters ``[h, I]`` of the links.

    Per link body ``j`` (body 0 is the cart) the first moment along the link axis
    ``m c_z`` (column ``10 j + 3``) and the inertia about the joint axis ``I_yy``
    (column ``10 j + 6``).  The link rows of every regressor of a planar chain depend on
    the other columns only through these (the regrouping of the module docstring of
    :mod:`tripend_pin.identification`).

    Parameters
    ----------
    n_links : int
        Number of links.

    Returns
    -------
    ndarray of int, shape (2 n,)
        ``[h_1..h_n, I_1..I_n]`` columns.
    """
    j = np.arange(1, n_links + 1)
    return np.concatenate([10 * j + 3, 10 * j + 6])


def acceleration_rows(robot: CartPendulum, Q: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Link rows of ``pin.computeJointTorqueRegressor`` in the base columns, sample by sample.

    Parameters
    ----------
    robot : CartPendulum
        The generated model (:meth:`CartPendulum.from_parameters`; its URDF joint coordinates).
    Q, V, A : ndarray, shape (R, nq)
        Joint positions, velocities and accelerations (relative coordinates).

    Returns
    -------
    ndarray, shape (R, n, 2 n)
        ``Y(q, v, a)[1:, base_columns(n)]``.

    Raises
    ------
    ArgumentError
        ``robot`` not a robot or arrays of different shapes.
    """
    check_robot(robot)
    if not Q.shape == V.shape == A.shape or Q.ndim != 2 or Q.shape[1] != robot.nq:
        raise ArgumentError(f"Q, V, A must have one shape (R, {robot.nq}), got {Q.shape}, {V.shape}, {A.shape}")
    cols = base_columns(robot.n_links)
    model, data = robot.model, robot.model.createData()
    out = np.empty((len(Q), robot.n_links, len(cols)))
    for r in range(len(Q)):
        out[r] = pin.computeJointTorqueRegressor(model, data, Q[r], V[r], A[r])[1:, cols]
    return out


def momentum_signals(robot: CartPendulum, Q: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The momentum form's regressors ``P`` (link momenta) and ``E`` (gravity minus ``dT/dq``), sample by sample.

    Parameters
    ----------
    robot : CartPendulum
        The generated model (:meth:`CartPendulum.from_parameters`; its URDF joint coordinates).
    Q, V : ndarray, shape (N, nq)
        Joint positions and velocities (relative coordinates).

    Returns
    -------
    P, E : ndarray, shape (N, n, 2 n)
        Link rows in the base columns: ``P pi = (M(q) v)_links``,
        ``E pi = (g(q) - dT/dq)_links`` (module docstring).  Computed in closed form where the
        native engine serves the robot (:func:`tripend_pin.native.batch.momentum_regressors`, the
        same rows to round-off), else with Pinocchio sample by sample.

    Raises
    ------
    ArgumentError
        ``robot`` not a robot or arrays of different shapes.
    """
    check_robot(robot)
    nq, n = robot.nq, robot.n_links
    if Q.shape != V.shape or Q.ndim != 2 or Q.shape[1] != nq:
        raise ArgumentError(f"Q and V must have one shape (N, {nq}), got {Q.shape}, {V.shape}")
    cols = base_columns(n)
    model, data = robot.model, robot.model.createData()
    free = pin.Model(model)
    free.gravity = pin.Motion.Zero()
    free_data = free.createData()
    N = len(Q)
    zero = np.zeros(nq)
    speed = np.maximum(np.abs(V).max(axis=1), 1e-3)
    eps = _FD_STEP / speed  # the step along v moves every angle by at most _FD_STEP
    Qp, Qm = Q + eps[:, None] * V, Q - eps[:, None] * V
    compiled = momentum_regressors(robot, cols)
    if compiled is not None:  # the closed form, checked against Pinocchio's regressors when built
        P, C, D, Dm = compiled(Q, V, Qp, Qm)
        return P, C - (D - Dm) / (2 * eps[:, None, None])
    # the full regressors (ten columns per body and a cart row) stored as they come, the link rows in the
    # base columns taken once at the end: a fancy index per call would cost as much as the call
    full = np.empty((4, N, nq, 10 * (model.njoints - 1)))
    P_f, C_f, D_f, Dm_f = full
    regressor = pin.computeJointTorqueRegressor
    for i, (q, v, qp, qm) in enumerate(zip(Q, V, Qp, Qm)):
        P_f[i] = regressor(free, free_data, q, zero, v)
        C_f[i] = regressor(model, data, q, v, zero)
        D_f[i] = regressor(free, free_data, qp, zero, v)
        Dm_f[i] = regressor(free, free_data, qm, zero, v)
    P, C, D, Dm = (f[:, 1:, cols] for f in full)
    # dT/dq = M'v - C v, with M'v the derivative of M(q) v along v (central difference)
    return P, C - (D - Dm) / (2 * eps[:, None, None])


def smoothing_kernel(half_width: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The filter of the momentum form: ``cos^4(pi tau / (2 T))`` on ``[-T, T]`` and its time derivative.

    Zero with three derivatives at both ends (its discrete sums converge fast), unit sum;
    its gain is ``1/2`` at ``0.65 / T`` Hz, below 1e-2 above ``1.4 / T`` Hz and below 1e-3
    above ``2 / T`` Hz (``T = 0.2`` s: 3.2, 7 and 10 Hz).

    Parameters
    ----------
    half_width : float
        ``T`` [s] (> 0, at least two samples).
    dt : float
        Sample interval [s].

    Returns
    -------
    F, dF : ndarray, shape (2 m + 1,)
        Kernel weights (sum 1) and derivative weights [1/s] at ``tau = -m dt .. m dt``:
        ``sum(F * x[k - j])`` smooths, ``sum(dF * x[k - j])`` is the derivative of the smoothed signal.

    Raises
    ------
    ParameterError
        A non-positive width or interval.
    ArgumentError
        A width shorter than two samples.
    """
    T, h = positive("half_width", half_width), positive("dt", dt)
    m = int(round(T / h))
    if m < 2:
        raise ArgumentError(f"half_width must be at least two samples ({2 * h:g} s), got {T:g} s")
    s = np.arange(-m, m + 1) * h / T
    c, sn = np.cos(0.5 * math.pi * s), np.sin(0.5 * math.pi * s)
    F = c**4
    dF = -2.0 * math.pi / T * c**3 * sn
    total = float(F.sum())
    return F / total, dF / total


def convolve_rows(X: np.ndarray, kernel: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``sum_j kernel[j] X[r + m - j]`` at the given rows (a centred convolution along axis 0).

    Parameters
    ----------
    X : ndarray, shape (N, ...)
        Signals, one sample per row.
    kernel : ndarray, shape (2 m + 1,)
        Weights at lags ``-m .. m``.
    rows : ndarray of int, shape (R,)
        Output rows, each in ``[m, N - m)``.

    Returns
    -------
    ndarray, shape (R, ...)

    Raises
    ------
    ArgumentError
        A row too close to the ends, an even kernel length.
    """
    m = len(kernel) // 2
    if len(kernel) != 2 * m + 1:
        raise ArgumentError(f"kernel length must be odd, got {len(kernel)}")
    if len(rows) and (rows.min() < m or rows.max() >= len(X) - m):
        raise ArgumentError(f"rows must lie in [{m}, {len(X) - m}), got [{rows.min()}, {rows.max()}]")
    flat = X.reshape(len(X), -1)
    valid = oaconvolve(flat, kernel[:, None], mode="valid", axes=0)  # row k is centred at X[k + m]
    return valid[rows - m].reshape((len(rows), *X.shape[1:]))
