"""Compiled loops over a time grid or a record: the Riccati equation's RK4, the momentum regressors.

* :func:`riccati_steps` integrates the differential Riccati equation backward with the RK4 of
  :func:`tripend_pin.control.riccati.riccati_backward` (the same operations, matrix products
  summed in another order);
* :func:`momentum_regressors` gives, for a robot the closed form represents, the four regressors
  of :func:`tripend_pin.identification.regressors.momentum_signals` at every sample of a record
  in closed form (absolute angles, mapped to Pinocchio's relative rows and base columns),
  checked against Pinocchio's ``computeJointTorqueRegressor`` at probe samples when built.

Both return None where the native engine cannot serve (no library, a robot the closed form does
not reproduce), and the callers then compute with numpy and Pinocchio.
"""

from __future__ import annotations

import ctypes
import weakref
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..model import CartPendulum, check_robot
from .build import engine_library
from .engine import engine_for

__all__ = ["riccati_steps", "momentum_regressors", "MOMENTUM_PROBE_TOL"]

#: Largest difference of the closed-form regressors from Pinocchio's at the probe samples (relative to
#: the largest entry) for :func:`momentum_regressors` to serve a robot.
MOMENTUM_PROBE_TOL = 1e-11

_VP, _I, _D = ctypes.c_void_p, ctypes.c_int, ctypes.c_double


def riccati_steps(A: np.ndarray, S: np.ndarray, Q: np.ndarray, h: float, X_T: np.ndarray) -> np.ndarray | None:
    """``riccati_backward``'s RK4 compiled: ``X(i h)`` from ``X(N h) = X_T`` (None without the library).

    Parameters
    ----------
    A, S : ndarray, shape (2N+1, m, m)
        ``A(j h / 2)`` and ``S = B R^-1 B^T`` at the half steps.
    Q : ndarray, shape (m, m)
        State weight.
    h : float
        Full step [s].
    X_T : ndarray, shape (m, m)
        Terminal condition.

    Returns
    -------
    ndarray, shape (N+1, m, m) or None
        Symmetrised after every step (NaN or inf entries when the solution blew up); None when
        there is no engine library or ``m`` exceeds the compiled scratch (34).
    """
    lib = engine_library()
    if lib is None:
        return None
    fn = lib.tp_riccati_backward
    fn.argtypes, fn.restype = [_I, _I, _VP, _VP, _VP, _D, _VP, _VP], _I
    A, S, Q, X_T = (np.ascontiguousarray(a, dtype=float) for a in (A, S, Q, X_T))
    N, m = (A.shape[0] - 1) // 2, A.shape[1]
    out = np.empty((N + 1, m, m))
    status = fn(N, m, A.ctypes.data, S.ctypes.data, Q.ctypes.data, float(h), X_T.ctypes.data, out.ctypes.data)
    return None if status < 0 else out


Regressors = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, ...]]
_momentum: weakref.WeakKeyDictionary[CartPendulum, Regressors | None] = weakref.WeakKeyDictionary()


def momentum_regressors(robot: CartPendulum, columns: np.ndarray) -> Regressors | None:
    """The momentum form's four regressors compiled for ``robot``, or None where they cannot serve.

    Parameters
    ----------
    robot : CartPendulum
        The model whose URDF joint coordinates the records use.
    columns : ndarray of int, shape (2 n,)
        Pinocchio's columns of the base parameters ``[h_1..h_n, I_1..I_n]``
        (:func:`tripend_pin.identification.regressors.base_columns`).

    Returns
    -------
    callable or None
        ``f(Q, V, Qp, Qm) -> (P, C, D, Dm)``: for relative positions and velocities ``Q, V``
        (shape (N, nq)) and the shifted positions ``Qp = Q + eps V``, ``Qm = Q - eps V``, the link
        rows (shape (N, n, 2 n)) of the regressors of ``M(Q) V``, ``C(Q, V) V + g(Q)``,
        ``M(Qp) V`` and ``M(Qm) V``.  None without the engine, or when the closed form differs
        from Pinocchio's regressors at the probe samples by more than :data:`MOMENTUM_PROBE_TOL`.
        Kept per robot object.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    if robot in _momentum:
        return _momentum[robot]
    lib, engine = engine_library(), engine_for(robot)
    made: Regressors | None = None
    if lib is not None and engine is not None:
        fn = lib.tp_momentum_signals
        fn.argtypes, fn.restype = [_VP, _I, _VP, _VP, _VP, _VP, _VP, _VP, _VP, _VP], _I
        n, maps = robot.n_links, robot.maps
        geometry = np.concatenate([[n, engine.constants.g], maps.phi[1:], robot.parameters.l, np.ones(2 * n),
                                   maps.L.ravel()]).astype(float)

        def regressors(Q: np.ndarray, V: np.ndarray, Qp: np.ndarray, Qm: np.ndarray) -> tuple[np.ndarray, ...]:
            arrays = [np.ascontiguousarray(a, dtype=float) for a in (Q, V, Qp, Qm)]
            N = arrays[0].shape[0]
            out = tuple(np.empty((N, n, 2 * n)) for _ in range(4))
            fn(geometry.ctypes.data, N, *(a.ctypes.data for a in arrays), *(o.ctypes.data for o in out))
            return out

        made = regressors if _agrees(robot, regressors, columns) else None
    _momentum[robot] = made
    return made


def _agrees(robot: CartPendulum, regressors: Regressors, columns: np.ndarray) -> bool:
    """The compiled regressors equal Pinocchio's at seeded probe samples."""
    rng = np.random.default_rng(0)
    nq = robot.nq
    Q, V = rng.uniform(-3.0, 3.0, (6, nq)), rng.uniform(-3.0, 3.0, (6, nq))
    P, C, _, _ = regressors(Q, V, Q, Q)
    model, data = robot.model, robot.model.createData()
    free = pin.Model(model)
    free.gravity = pin.Motion.Zero()
    free_data, zero = free.createData(), np.zeros(nq)
    ref_P = np.array([pin.computeJointTorqueRegressor(free, free_data, q, zero, v)[1:, columns] for q, v in zip(Q, V)])
    ref_C = np.array([pin.computeJointTorqueRegressor(model, data, q, v, zero)[1:, columns] for q, v in zip(Q, V)])
    scale = max(1.0, float(np.max(np.abs(ref_P))), float(np.max(np.abs(ref_C))))
    return bool(np.max(np.abs(P - ref_P)) <= MOMENTUM_PROBE_TOL * scale
                and np.max(np.abs(C - ref_C)) <= MOMENTUM_PROBE_TOL * scale)
