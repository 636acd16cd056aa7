"""Riccati equations: algebraic (CARE), differential (eq. 2.18) and periodic.

All functions work on sampled linear time-varying systems: ``A`` of shape
(2N+1, nx, nx) and ``B`` of shape (2N+1, nx, m) on a uniform *half-step* grid
``t_j = j h / 2`` of a horizon ``[0, N h]``.  The differential Riccati equation

    -dX/dt = X A + A^T X - X B R^-1 B^T X + Q,      X(t_f) = X_T        (2.18, 2.19)

is integrated backward with classical RK4 of step ``h``, whose middle stages
use the half-step samples, so the system is never interpolated.

Sign convention (used by the whole package): ``K = R^-1 B^T X`` and
``u = u* - K (x - x*)``.  The report's eq. 2.20 (``K = -R^-1 B^T X``) together
with eq. 2.21 (``u = u* - K dx``) would give positive feedback ``+R^-1 B^T X dx``;
one of the two minus signs is a slip.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import scipy.linalg

from .._validate import as_array
from ..errors import ArgumentError, ControlError, NonFiniteError, ParameterError, ShapeError
from ..native.batch import riccati_steps

__all__ = [
    "check_weights",
    "care",
    "riccati_backward",
    "periodic_riccati",
    "PeriodicRiccati",
    "monodromy",
]


def check_weights(Q: Any, R: Any, nx: int, m: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Validate LQR weights.

    Parameters
    ----------
    Q : array_like, shape (nx, nx) or (nx,)
        State weight (a vector is taken as the diagonal); symmetric positive semidefinite.
    R : float or array_like, shape (m, m)
        Input weight; symmetric positive definite.
    nx : int
        State dimension.
    m : int, optional
        Input dimension (default 1).

    Returns
    -------
    Q : ndarray, shape (nx, nx)
        Symmetrised state weight.
    R : ndarray, shape (m, m)
        Symmetrised input weight.

    Raises
    ------
    ArgumentError
        A weight that is not numeric (e.g. a string).
    ShapeError
        A weight of the wrong shape.
    NonFiniteError
        A weight holding NaN or inf.
    ParameterError
        A weight that is asymmetric, ``Q`` not PSD or ``R`` not PD.
    """
    Qa, Ra = _matrix("Q", Q), _matrix("R", R)
    if Qa.shape == (nx,):
        Qa = np.diag(Qa)
    Qa = as_array("Q", Qa, (nx, nx))
    if Ra.ndim == 0:
        Ra = Ra.reshape(1, 1)
    Ra = as_array("R", Ra, (m, m))
    for name, W in (("Q", Qa), ("R", Ra)):
        if not np.allclose(W, W.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.max(np.abs(W))))):
            raise ParameterError(f"{name} must be symmetric, max |{name} - {name}^T| = {np.max(np.abs(W - W.T)):.3g}")
    qmin = float(np.min(np.linalg.eigvalsh(Qa)))
    if qmin < -1e-10 * max(1.0, float(np.max(np.abs(Qa)))):
        raise ParameterError(f"Q must be positive semidefinite, smallest eigenvalue {qmin:.3g}")
    rmin = float(np.min(np.linalg.eigvalsh(Ra)))
    if rmin <= 0.0:
        raise ParameterError(f"R must be positive definite, smallest eigenvalue {rmin:.3g}")
    return 0.5 * (Qa + Qa.T), 0.5 * (Ra + Ra.T)


def _matrix(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; ArgumentError naming ``name`` if it is not numeric (e.g. a string)."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be a numeric array, got {value!r:.60}") from exc


def care(A: Any, B: Any, Q: Any, R: Any) -> np.ndarray:
    """Stabilising solution of the continuous algebraic Riccati equation.

    ``0 = X A + A^T X - X B R^-1 B^T X + Q`` (scipy's Schur method), checked:
    the residual must be small and ``A - B R^-1 B^T X`` Hurwitz.

    Parameters
    ----------
    A : array_like, shape (nx, nx)
        State matrix.
    B : array_like, shape (nx, m) or (nx,)
        Input matrix (a vector is taken as a single column).
    Q : array_like, shape (nx, nx) or (nx,)
        State weight (see :func:`check_weights`).
    R : float or array_like, shape (m, m)
        Input weight.

    Returns
    -------
    X : ndarray, shape (nx, nx)
        Symmetric positive semidefinite stabilising solution.

    Raises
    ------
    ArgumentError, ShapeError, NonFiniteError
        ``A`` or ``B`` not numeric, of the wrong shape, or holding NaN or inf.
    ArgumentError, ShapeError, NonFiniteError, ParameterError
        Bad weights (see :func:`check_weights`).
    ControlError
        No stabilising solution ((A, B) not stabilisable or (A, Q^1/2) with an
        unobservable mode on the imaginary axis).
    """
    A = _matrix("A", A)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ShapeError(f"A must be square, got shape {A.shape}")
    nx = A.shape[0]
    B = _matrix("B", B)
    if B.ndim == 1 and B.size == nx:
        B = B.reshape(nx, 1)
    if B.ndim != 2 or B.shape[0] != nx:
        raise ShapeError(f"B must have shape ({nx}, m), got shape {B.shape}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise NonFiniteError("A or B contains NaN or inf")
    Qa, Ra = check_weights(Q, R, nx, B.shape[1])
    try:
        X = scipy.linalg.solve_continuous_are(A, B, Qa, Ra)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ControlError(f"algebraic Riccati equation has no stabilising solution: {exc}") from exc
    X = 0.5 * (X + X.T)
    K = np.linalg.solve(Ra, B.T @ X)
    res = X @ A + A.T @ X - X @ B @ K + Qa
    scale = max(1.0, float(np.max(np.abs(X))), float(np.max(np.abs(Qa))))
    if not np.all(np.isfinite(X)) or np.max(np.abs(res)) > 1e-6 * scale:
        raise ControlError(f"algebraic Riccati solution is inaccurate (residual {np.max(np.abs(res)):.3g})")
    eig = np.linalg.eigvals(A - B @ K)
    if np.max(eig.real) >= 0.0:
        raise ControlError(f"algebraic Riccati solution is not stabilising (max Re eig {np.max(eig.real):.3g})")
    return X


def _check_grid(A: np.ndarray, B: np.ndarray) -> tuple[int, int, int]:
    A = np.asarray(A)
    B = np.asarray(B)
    if A.ndim != 3 or A.shape[1] != A.shape[2] or A.shape[0] < 3 or A.shape[0] % 2 != 1:
        raise ShapeError(f"A must have shape (2N+1, nx, nx) with N >= 1, got shape {A.shape}")
    if B.ndim != 3 or B.shape[:2] != A.shape[:2]:
        raise ShapeError(f"B must have shape ({A.shape[0]}, {A.shape[1]}, m), got shape {B.shape}")
    return (A.shape[0] - 1) // 2, A.shape[1], B.shape[2]


def _rhs(X: np.ndarray, A: np.ndarray, S: np.ndarray, Q: np.ndarray) -> np.ndarray:
    XA = X.dot(A)  # ndarray.dot: far less call overhead than @ for these small matrices
    return XA + XA.T - X.dot(S).dot(X) + Q


def riccati_backward(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, h: float,
                     X_T: np.ndarray) -> np.ndarray:
    """Integrate eq. 2.18 backward over the sampled horizon.

    Parameters
    ----------
    A : ndarray, shape (2N+1, nx, nx)
        ``A(j h / 2)``.
    B : ndarray, shape (2N+1, nx, m)
        ``B(j h / 2)``.
    Q : ndarray, shape (nx, nx)
        State weight (validated, e.g. by :func:`check_weights`).
    R : ndarray, shape (m, m)
        Input weight (validated).
    h : float
        Full step [s].
    X_T : ndarray, shape (nx, nx)
        Terminal condition at ``t = N h``.

    Returns
    -------
    X : ndarray, shape (N+1, nx, nx)
        ``X(i h)``, symmetric.

    Raises
    ------
    ShapeError
        ``A`` or ``B`` not on a half-step grid.
    ControlError
        The solution blew up (NaN/inf).
    """
    N, nx, _ = _check_grid(A, B)
    Rinv = np.linalg.inv(R)
    S = B @ Rinv @ np.swapaxes(B, 1, 2)  # (2N+1, nx, nx)
    out = riccati_steps(A, S, Q, h, X_T)  # the same steps compiled (None without the native engine)
    if out is None:
        out = np.empty((N + 1, nx, nx))
        X = np.array(X_T, dtype=float)
        out[N] = X
        h2, h6 = 0.5 * h, h / 6.0
        for i in range(N - 1, -1, -1):
            j = 2 * i
            # backward in time: dX/ds = F(X, t), s = t_f - t
            k1 = _rhs(X, A[j + 2], S[j + 2], Q)
            k2 = _rhs(X + h2 * k1, A[j + 1], S[j + 1], Q)
            k3 = _rhs(X + h2 * k2, A[j + 1], S[j + 1], Q)
            k4 = _rhs(X + h * k3, A[j], S[j], Q)
            X = X + h6 * (k1 + 2.0 * (k2 + k3) + k4)
            X = 0.5 * (X + X.T)
            out[i] = X
    if not np.all(np.isfinite(out)):
        raise ControlError("differential Riccati solution diverged (NaN or inf); reduce the step or the weights")
    return out


@dataclasses.dataclass(frozen=True)
class PeriodicRiccati:
    """Periodic solution of the differential Riccati equation.

    Attributes
    ----------
    X : ndarray, shape (N+1, nx, nx)
        ``X(i h)`` over one period (from the last backward pass).
    changes : ndarray, shape (n_periods,)
        Period-to-period change ``max_t |X_k(t) - X_{k-1}(t)| / max_t |X_k(t)|``
        (max-abs entry norms) after each backward pass (the first is NaN: no predecessor).
    n_periods : int
        Number of backward passes over one period.
    converged : bool
        The last change is below the tolerance.
    """

    X: np.ndarray
    changes: np.ndarray
    n_periods: int
    converged: bool

    @property
    def change(self) -> float:
        """Final period-to-period relative change."""
        return float(self.changes[-1])


def periodic_riccati(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, h: float, *,
                     X_T: np.ndarray | None = None, periods: int = 10, extra_periods: int = 2,
                     tol: float = 1e-8, max_periods: int = 200) -> PeriodicRiccati:
    """Periodic Riccati solution by repeated backward integration (report section 2.2).

    Starting from ``X_T`` (zero by default, Theorem 1 of Jahn et al.), integrate
    backward over ``periods`` periods, continue until the period-to-period
    change is below ``tol`` (at most ``max_periods``), then ``extra_periods``
    more; the solution over one period is the last pass.

    Parameters
    ----------
    A, B : ndarray, shapes (2N+1, nx, nx), (2N+1, nx, m)
        One period, ``A[0] == A[-1]`` up to the orbit's periodicity.
    Q, R, h :
        As in :func:`riccati_backward` (``h`` the full step [s]).
    X_T : ndarray, shape (nx, nx), optional
        Terminal condition of the first backward pass (default zero).
    periods : int, optional
        Minimum number of backward passes before the tolerance is tested (default 10).
    extra_periods : int, optional
        Passes added once the tolerance is met or ``max_periods`` reached (default 2).
    max_periods : int, optional
        Pass count after which the extra passes start even without convergence (default 200).
    tol : float, optional
        Tolerance on the relative period-to-period change (default 1e-8).

    Returns
    -------
    PeriodicRiccati
        The last pass, the history of changes and the convergence flag.

    Raises
    ------
    ShapeError
        ``A`` or ``B`` not on a half-step grid.
    ParameterError
        ``periods < 1``, ``extra_periods < 0`` or ``max_periods < periods``.
    ControlError
        The solution blew up (NaN/inf).
    """
    N, nx, _ = _check_grid(A, B)
    if periods < 1 or extra_periods < 0 or max_periods < periods:
        raise ParameterError(f"need periods >= 1, extra_periods >= 0, max_periods >= periods; got "
                             f"{periods}, {extra_periods}, {max_periods}")
    X_end = np.zeros((nx, nx)) if X_T is None else np.asarray(X_T, float)
    changes: list[float] = []
    prev: np.ndarray | None = None
    k = 0
    extra_done = -1
    while True:
        Xs = riccati_backward(A, B, Q, R, h, X_end)
        k += 1
        if prev is None:
            changes.append(float("nan"))
        else:
            changes.append(float(np.max(np.abs(Xs - prev)) / max(np.max(np.abs(Xs)), 1e-300)))
        prev = Xs
        X_end = Xs[0]
        if extra_done >= 0:
            extra_done += 1
            if extra_done >= extra_periods:
                break
        elif k >= periods and (changes[-1] < tol or k >= max_periods):
            extra_done = 0
            if extra_periods == 0:
                break
    return PeriodicRiccati(X=prev, changes=np.asarray(changes), n_periods=k,
                           converged=bool(changes[-1] < tol))


def monodromy(A: np.ndarray, h: float) -> np.ndarray:
    """State-transition matrix of ``dx/dt = A(t) x`` over the sampled horizon (RK4).

    Parameters
    ----------
    A : ndarray, shape (2N+1, nx, nx)
        Samples on the half-step grid (closed loop: ``A - B K``).
    h : float
        Full step [s].

    Returns
    -------
    Phi : ndarray, shape (nx, nx)
        ``Phi(N h, 0)``; for a periodic system its eigenvalues are the Floquet multipliers.

    Raises
    ------
    ShapeError
        ``A`` not on a half-step grid.
    """
    A = np.asarray(A, float)
    if A.ndim != 3 or A.shape[1] != A.shape[2] or A.shape[0] < 3 or A.shape[0] % 2 != 1:
        raise ShapeError(f"A must have shape (2N+1, nx, nx) with N >= 1, got shape {A.shape}")
    N, nx = (A.shape[0] - 1) // 2, A.shape[1]
    P = np.eye(nx)
    for i in range(N):
        j = 2 * i
        k1 = A[j].dot(P)
        k2 = A[j + 1].dot(P + 0.5 * h * k1)
        k3 = A[j + 1].dot(P + 0.5 * h * k2)
        k4 = A[j + 2].dot(P + h * k3)
        P = P + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return P
