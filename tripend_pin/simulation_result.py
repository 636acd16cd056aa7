"""The result of a closed-loop simulation (:class:`SimulationResult`) and its events (:class:`SimulationEvent`).

Made by :func:`tripend_pin.simulate.simulate` (where both are also importable).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .state import wrap_angle_error

__all__ = ["SimulationResult", "SimulationEvent", "TERMINAL_EVENTS"]

TERMINAL_EVENTS = ("nonfinite", "runaway", "track_end")


@dataclasses.dataclass(frozen=True)
class SimulationEvent:
    """Something that happened during a simulation.

    Attributes
    ----------
    time : float
        Simulation time [s].
    kind : str
        One of ``"nonfinite", "runaway", "track_end"`` (terminal) or
        ``"saturation", "speed_limit", "impulse"``.
    detail : str
        Human-readable detail (value and limit).
    """

    time: float
    kind: str
    detail: str = ""

    @property
    def terminal(self) -> bool:
        """True when the event stopped the simulation."""
        return self.kind in TERMINAL_EVENTS


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Sampled closed-loop trajectory.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s] (every hold instant, plus the final time).
    x : ndarray, shape (N, nx)
        Plant state at ``t`` (true state, without measurement noise).
    u : ndarray, shape (N,)
        Cart acceleration [m/s^2] applied at ``t``: the (saturated) command with
        ``input="acceleration"``, the plant's resulting cart acceleration with
        ``input="force"``.
    force : ndarray, shape (N,)
        Cart force [N] at ``t``: the applied (saturated) force with
        ``input="force"``, the plant force needed for ``u`` otherwise.
    saturated : ndarray of bool, shape (N,)
        The command was clipped to the plant's limit at this sample.
    reference : ndarray, shape (N, nx)
        Controller reference ``x*(t)`` when the controller has
        ``reference_state(t)``, else all NaN (see ``has_reference``).
    error : ndarray, shape (N, nx)
        ``x - x*`` with angle errors wrapped to (-pi, pi] (NaN without reference).
        The reference comes from ``controller.reference_states(ts)`` (vectorised) or
        ``controller.reference_state(t)``.
    events : list of SimulationEvent
    success : bool
        True when the run reached ``duration`` without a terminal event.
    message : str
    input : str
        ``"force"`` or ``"acceleration"``.
    n_links : int
        Number of links of the plant (the angle components are ``x[:, 1:1 + n_links]``).
    x_hat : ndarray, shape (N, nx)
        The estimator's state given to the controller at ``t`` (all NaN without an
        estimator, see ``has_estimate``).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    force: np.ndarray
    saturated: np.ndarray
    reference: np.ndarray
    error: np.ndarray
    events: list[SimulationEvent]
    success: bool
    message: str
    input: str
    n_links: int
    x_hat: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.x_hat is None:
            object.__setattr__(self, "x_hat", np.full_like(self.x, np.nan))

    @property
    def has_estimate(self) -> bool:
        """True when the run was closed through sensors and an estimator."""
        return bool(np.all(np.isfinite(self.estimate)))

    @property
    def estimate(self) -> np.ndarray:
        """The estimates ``x_hat`` as an array, shape (N, nx) (all NaN without an estimator)."""
        return np.asarray(self.x_hat)

    @property
    def estimation_error(self) -> np.ndarray:
        """``x_hat - x`` with angle errors wrapped to (-pi, pi], shape (N, nx) (NaN without an estimator)."""
        return wrap_angle_error(self.estimate - self.x, self.n_links)

    @property
    def has_reference(self) -> bool:
        """True when tracking errors were computed."""
        return bool(np.all(np.isfinite(self.reference)))

    @property
    def final_state(self) -> np.ndarray:
        """Last recorded state, shape (nx,)."""
        return self.x[-1].copy()

    @property
    def final_error(self) -> np.ndarray:
        """Wrapped tracking error at the last sample, shape (nx,) (NaN without reference)."""
        return self.error[-1].copy()

    @property
    def max_angle_error(self) -> float:
        """Largest wrapped link-angle tracking error over the run [rad] (NaN without reference)."""
        if not self.has_reference:
            return float("nan")
        return float(np.max(np.abs(self.error[:, 1:1 + self.n_links])))

    @property
    def max_cart_error(self) -> float:
        """Largest cart-position tracking error [m] (NaN without reference)."""
        if not self.has_reference:
            return float("nan")
        return float(np.max(np.abs(self.error[:, 0])))

    def events_of(self, kind: str) -> list[SimulationEvent]:
        """The events of one kind.

        Parameters
        ----------
        kind : str
            An event kind (see :class:`SimulationEvent`).

        Returns
        -------
        list of SimulationEvent
            In the order they were recorded (time order); empty for a kind that did not occur.
        """
        return [e for e in self.events if e.kind == kind]
