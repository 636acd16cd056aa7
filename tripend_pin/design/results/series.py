"""Cart trajectories as finite sine or cosine series (report eq. 2.8).

``basis="sine"``  (eq. 2.8, with an affine term for non-zero end positions)::

    x_c(t) = x_0 + (x_T - x_0) t / T + sum_{k=1}^{K} c_k sin(k pi t / T)

``basis="cosine"`` (the reference notebooks' swing-up)::

    x_c(t) = sum_{k=0}^{K-1} c_k cos(k pi t / T)

``K = n_params + 2``.  The two leading coefficients are *fixed* by the cart's
boundary conditions for every value of the free parameters ``p`` (the last
``n_params`` coefficients): for the sine basis the end velocities (the end
positions hold by construction), for the cosine basis the end positions (its end
velocities are zero by construction, so only rest-to-rest cart motions can be
expressed).  The fixed coefficients are affine in ``p``, hence so is the cart
acceleration ``u(t, p) = u_0(t) + G(t) p``: this gives the BVP Jacobian d/dp.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..._validate import as_count, as_scalar, as_vector
from ...errors import ArgumentError, ParameterError
from ...native import SeriesInput

__all__ = ["CartSeries", "BASES"]


BASES = ("sine", "cosine")


@dataclass(frozen=True)
class CartSeries:
    """Cart position series with fixed leading coefficients.

    Parameters
    ----------
    basis : {"sine", "cosine"}
        Basis functions (see the module docstring).
    duration : float
        T [s], > 0.
    n_params : int
        Number of free coefficients, >= 0.
    x0, v0, xT, vT : float, optional
        Cart position [m] and velocity [m/s] at t = 0 and t = T (default 0; the
        cosine basis needs ``v0 = vT = 0``).

    Raises
    ------
    ArgumentError
        Unknown ``basis``, or the cosine basis with non-zero end velocities.
    ParameterError
        ``duration`` not > 0, or ``n_params`` not an integer >= 0.
    ShapeError, NonFiniteError
        ``duration`` not a finite number.
    """

    basis: str
    duration: float
    n_params: int
    x0: float = 0.0
    v0: float = 0.0
    xT: float = 0.0
    vT: float = 0.0
    _F: np.ndarray = field(init=False, repr=False, compare=False)
    _f: np.ndarray = field(init=False, repr=False, compare=False)
    _w: np.ndarray = field(init=False, repr=False, compare=False)
    _Cj: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.basis not in BASES:
            raise ArgumentError(f"basis must be one of {BASES}, got {self.basis!r}")
        T = as_scalar("duration", self.duration)
        if T <= 0:
            raise ParameterError(f"duration must be > 0, got {T}")
        object.__setattr__(self, "n_params", as_count("n_params", self.n_params, 0))
        if self.basis == "cosine" and (self.v0 != 0.0 or self.vT != 0.0):
            raise ArgumentError("the cosine basis has zero cart velocity at both ends; "
                                "use basis='sine' for v0, vT != 0")
        K = self.n_params + 2
        w = self.omegas
        # Two linear conditions on the leading pair (c_1, c_2) or (c_0, c_1):  A c_fixed + P p = b
        if self.basis == "sine":
            slope = (self.xT - self.x0) / T
            A = np.array([[w[0], w[1]], [w[0] * -1.0, w[1] * 1.0]])  # velocity at 0 and T: cos(k pi) = (-1)^k
            P = np.array([w[2:], w[2:] * (-1.0) ** np.arange(3, K + 1)])
            b = np.array([self.v0 - slope, self.vT - slope])
        else:
            A = np.array([[1.0, 1.0], [1.0, -1.0]])
            P = np.array([np.ones(K - 2), (-1.0) ** np.arange(2, K)])
            b = np.array([self.x0, self.xT])
        Ainv = np.linalg.inv(A)
        object.__setattr__(self, "_F", -Ainv @ P)  # c_fixed = F p + f
        object.__setattr__(self, "_f", Ainv @ b)
        object.__setattr__(self, "_w", w)
        object.__setattr__(self, "_Cj", np.vstack([self._F, np.eye(self.n_params)]))

    @property
    def omegas(self) -> np.ndarray:
        """Angular frequencies k pi / T of the basis functions, shape (n_params + 2,)."""
        K = self.n_params + 2
        k = np.arange(1, K + 1) if self.basis == "sine" else np.arange(0, K)
        return k * np.pi / self.duration

    def coefficients(self, p: np.ndarray) -> np.ndarray:
        """All coefficients ``c`` (fixed ones first), shape (n_params + 2,).

        Parameters
        ----------
        p : array_like, shape (n_params,)
            Free coefficients [m].

        Returns
        -------
        ndarray, shape (n_params + 2,)
            ``c``: the two fixed coefficients, then ``p``.

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``p``.
        """
        p = as_vector("p", p, self.n_params)
        return np.concatenate([self._F @ p + self._f, p])

    def coefficient_jacobian(self) -> np.ndarray:
        """d c / d p, shape (n_params + 2, n_params) (constant: c is affine in p).

        Returns
        -------
        ndarray, shape (n_params + 2, n_params)
            A copy of the constant Jacobian.
        """
        return self._Cj.copy()

    def acceleration_kernel(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Constants of a fast scalar evaluation of the cart acceleration for fixed ``p``.

        Returns ``(w, a, G, sine)`` such that at a time ``t`` (a float), with
        ``s = sin(w t)`` if ``sine`` else ``cos(w t)``: ``u(t) = a . s`` and
        ``du/dp(t) = s @ G``; ``a`` has shape (n_params + 2,), ``G`` shape
        (n_params + 2, n_params).  Used by the integrators' right-hand sides.

        Parameters
        ----------
        p : array_like, shape (n_params,)
            Free coefficients [m].

        Returns
        -------
        w : ndarray, shape (n_params + 2,)
            Angular frequencies [rad/s] (:attr:`omegas`).
        a : ndarray, shape (n_params + 2,)
            Acceleration amplitudes ``-w^2 c`` [m/s^2].
        G : ndarray, shape (n_params + 2, n_params)
            ``-w^2`` times :meth:`coefficient_jacobian`.
        sine : bool
            True for the sine basis.

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``p``.
        """
        w2 = -self._w ** 2
        return self._w, w2 * self.coefficients(p), w2[:, None] * self._Cj, self.basis == "sine"

    def acceleration_input(self, p: np.ndarray, sensitivities: bool = False) -> SeriesInput:
        """The cart acceleration of ``p`` as the compiled engine's input (:meth:`acceleration_kernel`).

        Parameters
        ----------
        p : array_like, shape (n_params,)
            Free coefficients [m].
        sensitivities : bool, optional
            Include ``d amp / d p`` (for the variational equations).

        Returns
        -------
        SeriesInput

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``p``.
        """
        w, a, G, sine = self.acceleration_kernel(p)
        return SeriesInput(w, a, sine, G if sensitivities else None)

    def _basis(self, t: np.ndarray, order: int) -> np.ndarray:
        """Basis function derivatives of ``order`` at times t: shape (len(t), K)."""
        w = self.omegas
        arg = np.outer(t, w)
        funcs: tuple[Callable[[np.ndarray], np.ndarray], ...]  # the derivatives of orders 0 .. 3
        if self.basis == "sine":
            funcs = (np.sin, np.cos, lambda a: -np.sin(a), lambda a: -np.cos(a))
        else:
            funcs = (np.cos, lambda a: -np.sin(a), lambda a: -np.cos(a), np.sin)
        return funcs[order % 4](arg) * w ** order

    def evaluate(self, t: np.ndarray | float, p: np.ndarray, order: int = 0) -> np.ndarray:
        """Cart position (order 0), velocity (1), acceleration (2) or jerk (3) at times t, shape (len(t),).

        Parameters
        ----------
        t : float or array_like, shape (M,)
            Times [s].
        p : array_like, shape (n_params,)
            Free coefficients [m].
        order : int, optional
            Time-derivative order (default 0).

        Returns
        -------
        ndarray, shape (M,)
            Position [m], velocity [m/s], acceleration [m/s^2] or jerk [m/s^3].

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``p``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = self._basis(t, order) @ self.coefficients(p)
        if self.basis == "sine":
            slope = (self.xT - self.x0) / self.duration
            if order == 0:
                out = out + self.x0 + slope * t
            elif order == 1:
                out = out + slope
        return out

    def acceleration_jacobian(self, t: np.ndarray) -> np.ndarray:
        """d u(t) / d p for u = cart acceleration, shape (len(t), n_params).

        Parameters
        ----------
        t : float or array_like, shape (M,)
            Times [s].

        Returns
        -------
        ndarray, shape (M, n_params)
            Sensitivity of the cart acceleration to ``p`` [1/s^2].
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return self._basis(t, 2) @ self.coefficient_jacobian()
