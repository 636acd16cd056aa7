"""Piecewise-cubic schedules: the tables a time-varying controller evaluates at every step.

:class:`CubicTable` is a not-a-knot cubic spline on a uniform grid whose scalar
evaluation is O(1) (one index, one polynomial); :class:`GainSchedule` is what a
:class:`~tripend_pin.control.tvlqr.TVLQR` evaluates: the reference state, the
feedforward and the gain row as one table, with the rule that maps controller time
to table time.  Code generators (:mod:`tripend_pin.export`) read a schedule's
arrays and reproduce :meth:`GainSchedule.acceleration` operation by operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ..native import ChainEngine, ScheduleLaw, engine_library
from ..state import wrap_angle

__all__ = ["CubicTable", "GainSchedule", "feedback"]


class CubicTable:
    """Not-a-knot cubic spline of samples on a uniform grid, clamped outside the grid.

    Parameters
    ----------
    step : float
        Grid spacing [s], > 0 (not checked).
    Y : array_like, shape (M, ...)
        Samples at ``0, step, ..., (M - 1) step``, M >= 2.

    Attributes
    ----------
    step : float
        Grid spacing [s].
    coefficients : ndarray, shape (M - 1, 4, ...)
        Polynomial coefficients of each interval, highest power first: on
        interval ``i`` the value at ``tau`` is ``c0 s^3 + c1 s^2 + c2 s + c3``
        with ``s = tau - i step``.

    Notes
    -----
    The interval of ``tau`` is ``i = int(tau / step)`` clipped to ``[0, M - 2]``
    (truncation, so a ``tau`` below zero uses the first polynomial and one beyond the
    grid the last, extrapolated).
    """

    def __init__(self, step: float, Y: np.ndarray) -> None:
        Y = np.asarray(Y, float)
        cs = CubicSpline(np.arange(Y.shape[0]) * step, Y, axis=0)
        self.coefficients = np.ascontiguousarray(np.moveaxis(cs.c, 0, 1))  # (M-1, 4, ...)
        self.coefficients.setflags(write=False)
        self.step = float(step)
        self._last = Y.shape[0] - 2

    def __call__(self, tau: float) -> np.ndarray:
        """Value at one table time, shape ``Y.shape[1:]``.

        Parameters
        ----------
        tau : float
            Table time [s].

        Returns
        -------
        ndarray
            The spline's value, computed as ``((s^3 c0 + s^2 c1) + s c2) + c3`` with
            ``s^3 = (s s) s``, each product rounded and the sums taken left to right (no
            fused multiply-add), so that generated code can reproduce it bit for bit.
        """
        i = int(tau / self.step)
        i = 0 if i < 0 else (self._last if i > self._last else i)
        s = tau - i * self.step
        s2 = s * s  # local powers: a table is shared by the threads that evaluate one controller
        return np.einsum("i,i...->...", np.array((s2 * s, s2, s, 1.0)), self.coefficients[i])  # sequential, no BLAS

    def many(self, taus: np.ndarray) -> np.ndarray:
        """Values at many table times (vectorised; not bit-identical to :meth:`__call__`).

        Parameters
        ----------
        taus : ndarray, shape (M,)
            Table times [s].

        Returns
        -------
        ndarray, shape (M,) + Y.shape[1:]
        """
        i = np.clip((taus / self.step).astype(int), 0, self._last)
        s = (taus - i * self.step)[:, None]
        c = self.coefficients[i]
        return ((c[:, 0] * s + c[:, 1]) * s + c[:, 2]) * s + c[:, 3]


@dataclass(frozen=True)
class GainSchedule:
    """The schedule of a time-varying LQR: reference, feedforward and gain as one cubic table.

    Attributes
    ----------
    table : CubicTable
        Columns ``[x* (nx), u* (1), K (nx)]`` on a grid of step ``table.step``.
    n_links : int
        Number of links: state components ``1 .. n_links`` are angles, wrapped.
    t_start : float
        Controller time at which the manoeuvre starts [s].
    duration : float
        Manoeuvre duration ``T`` [s].
    periodic : bool
        Periodic: table time is ``tau - k T`` with ``k = floor(tau / T)``, and the
        reference gains ``k * offset``; otherwise table time is clamped to ``[0, T]``.
    offset : ndarray, shape (nx,)
        Change of the reference state over one period (the extra link turns; zero
        rates); zeros for a non-periodic manoeuvre.
    """

    table: CubicTable
    n_links: int
    t_start: float
    duration: float
    periodic: bool
    offset: np.ndarray

    @property
    def nx(self) -> int:
        """State dimension ``2 (n_links + 1)``."""
        return 2 * (self.n_links + 1)

    def table_time(self, t: float) -> tuple[float, float]:
        """Table time and period count ``(tau, k)`` of controller time ``t`` [s].

        Parameters
        ----------
        t : float
            Controller time [s].

        Returns
        -------
        tau : float
            Time into the table [s].
        k : float
            Number of whole periods elapsed (0 for a non-periodic manoeuvre).
        """
        tau = t - self.t_start
        if self.periodic:
            k = math.floor(tau / self.duration)
            return tau - k * self.duration, float(k)
        return min(max(tau, 0.0), self.duration), 0.0

    def acceleration(self, t: float, x: np.ndarray) -> float:
        """Feedback law ``u*(t) - K(t) wrap(x - x*(t))`` [m/s^2] (unchecked arguments).

        Parameters
        ----------
        t : float
            Controller time [s].
        x : ndarray, shape (nx,)
            State (report order, absolute angles).

        Returns
        -------
        float
            Cart acceleration [m/s^2] (:func:`feedback`).
        """
        tau, k = self.table_time(t)
        r = self.table(tau).tolist()
        nx = len(r) // 2
        ref = r[:nx]
        if k:
            ref = [a + k * b for a, b in zip(ref, self.offset.tolist())]
        return feedback(r[nx], r[nx + 1:], x.tolist(), ref, self.n_links)

    def compiled(self, engine: ChainEngine | None = None) -> ScheduleLaw | None:
        """:meth:`acceleration` compiled (the same result bit for bit), or None without the native engine.

        Parameters
        ----------
        engine : ChainEngine, optional
            The controller's model, for the compiled law's cart force
            (:meth:`~tripend_pin.native.plant.ScheduleLaw.force`).

        Returns
        -------
        ScheduleLaw or None
            None when the native engine library is not available
            (:func:`~tripend_pin.native.build.engine_library`).
        """
        if engine_library() is None:
            return None
        return ScheduleLaw(self.table.coefficients, self.table.step, self.n_links, self.t_start, self.duration,
                           self.periodic, self.offset, engine)


def feedback(u_ff: float, gain: list[float], x: list[float], ref: list[float], n_links: int) -> float:
    """The law ``u_ff - sum_j K_j e_j`` with ``e = x - ref``, angle errors wrapped to (-pi, pi].

    Plain floats, the products summed left to right (no fused multiply-add, no
    compensated summation), so that generated code reproduces it bit for bit; every
    feedback law of the package's LQR controllers is this one.

    Parameters
    ----------
    u_ff : float
        Feedforward cart acceleration [m/s^2].
    gain : list of float, length nx
        Gain row ``K``.
    x, ref : list of float, length nx
        Measured and reference state (report order, absolute angles).
    n_links : int
        Components ``1 .. n_links`` are angles.

    Returns
    -------
    float
        Cart acceleration [m/s^2].
    """
    acc = 0.0
    for j, (kj, xj, rj) in enumerate(zip(gain, x, ref)):
        e = xj - rj
        if 0 < j <= n_links:
            e = wrap_angle(e)
        acc += kj * e
    return u_ff - acc
