"""Simulated rig sensors: quantised encoders, noise and a measurement delay; the dirty-derivative baseline.

A rig measures only positions: an encoder in every joint (it counts the
*relative* joint angle ``phi_i``, the URDF joint coordinate, see
:meth:`~tripend_pin.model.CartPendulum.to_relative`) and a linear encoder on the
cart.  :class:`Sensors` describes them; :meth:`Sensors.measure` maps a true
state (report order, absolute angles) to the measurement

    ``y = [x_c, phi_1, ..., phi_n]``  (shape (nq,), m and rad),

and :meth:`Sensors.channel` starts one simulation run's stream of readings
(noise generator and delay line of its own), which is what
:func:`tripend_pin.simulate.simulate` reads at every control sample.

Quantisation
------------
Every reading is **rounded to the nearest** grid point (``step * round(value /
step)``, ``step = 2 pi / counts`` for a joint, ``cart_resolution`` for the cart):
an incremental encoder zeroed at a line of its disc reads ``floor``, but its
zero is arbitrary, and a rounding grid has a zero-mean error, uniform in
``[-step/2, step/2]`` (variance ``step^2 / 12``, which is the default
measurement covariance of :class:`~tripend_pin.estimation.EKF`).  The joint
encoders are multi-turn counters: a link that turns over reads ``phi + 2 pi``,
never a wrapped angle.  ``counts=None`` / ``cart_resolution=None`` is an exact
(unquantised) sensor.

Noise and delay
---------------
Optional Gaussian noise (std ``noise``, one value or one per reading) is added
to the true reading *before* quantisation (electrical jitter of the edges).
The generator is ``np.random.default_rng(seed)``, created anew by each
:meth:`Sensors.channel` (each simulation run sees the same noise).  A delay of
``d`` samples gives, at sample ``k``, the reading taken at sample ``k - d``
(samples before the first repeat the first reading: the rig was at rest
before).  The default ``delay=1`` is the rig's: the encoders are latched at the
sample, read by the controller, and the command computed from them acts one
sample later; :class:`~tripend_pin.estimation.EKF` has the same default.

Dirty derivative
----------------
:class:`DirtyDerivative` is the estimator a rig without a model uses: positions
as read, velocities by backward differences through a first-order low-pass
``w / (s + w)`` (backward Euler: ``v_k = (v_{k-1} + w (q_k - q_{k-1})) /
(1 + w dt)``).  It follows the estimator protocol of
:mod:`tripend_pin.estimation` (``reset(x0)``, ``update(y, u)``).
"""

from __future__ import annotations

import collections
import dataclasses
import math
from typing import Any

import numpy as np

from ._validate import as_count, as_vector, fast_vector, positive
from .errors import ArgumentError, ParameterError, ShapeError
from .model import CartPendulum, check_robot

__all__ = ["Sensors", "SensorChannel", "DirtyDerivative", "RIG_SENSORS"]


def _counts(value: Any) -> int | tuple[int, ...] | None:
    if value is None:
        return None
    if isinstance(value, (tuple, list, np.ndarray)):
        out = tuple(as_count(f"counts[{j}]", c, 4) for j, c in enumerate(value))
        if not out:
            raise ShapeError("counts must be one integer or one per joint, got an empty sequence")
        return out
    return as_count("counts", value, 4)


@dataclasses.dataclass(frozen=True)
class Sensors:
    """Quantised position sensors of the rig (joint encoders, cart encoder), optional noise and delay.

    Parameters
    ----------
    counts : int, sequence of int (n_links,) or None
        Joint encoder counts per revolution (>= 4), one for all joints or one per
        joint; None for exact joint angles.  Default 4096.
    cart_resolution : float or None
        Cart encoder resolution [m] (> 0); None for an exact cart position.  Default 10 um.
    noise : float or sequence of float (nq,)
        Std of the Gaussian noise added to each reading before quantisation
        ``[m, rad, ..., rad]`` (>= 0).  Default 0.
    delay : int
        Measurement delay in samples (>= 0).  Default 1 (see the module docstring).
    seed : int
        Seed of the noise generator (a non-negative integer).

    Raises
    ------
    ParameterError
        A count below 4 or not an integer, a resolution not > 0, a negative
        noise, a negative or non-integral delay.
    ArgumentError
        A seed that is not a non-negative integer.
    ShapeError
        ``noise`` neither a scalar nor a vector.
    """

    counts: int | tuple[int, ...] | None = 4096
    cart_resolution: float | None = 10e-6
    noise: float | tuple[float, ...] = 0.0
    delay: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "counts", _counts(self.counts))
        if self.cart_resolution is not None:
            object.__setattr__(self, "cart_resolution", positive("cart_resolution", self.cart_resolution))
        raw: Any = self.noise
        noise = None if isinstance(raw, str) else np.asarray(raw, dtype=float)
        if noise is None or noise.ndim > 1:
            raise ShapeError(f"noise must be a number or a vector of one std per reading, got {self.noise!r:.80}")
        if noise.ndim == 1:
            noise_v = as_vector("noise", noise, noise.size)
            if np.any(noise_v < 0):
                raise ParameterError(f"noise must be >= 0, got {noise_v}")
            object.__setattr__(self, "noise", tuple(float(s) for s in noise_v))
        else:
            object.__setattr__(self, "noise", positive("noise", float(noise), strict=False))
        object.__setattr__(self, "delay", as_count("delay", self.delay, 0))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ArgumentError(f"seed must be a non-negative integer, got {self.seed!r:.80}")

    # ------------------------------------------------------------------ grids
    def steps(self, robot: CartPendulum) -> np.ndarray:
        """Quantisation steps of the readings ``[x_c, phi_1..phi_n]`` (0 for an exact reading).

        Parameters
        ----------
        robot : CartPendulum
            The robot (gives the number of joints).

        Returns
        -------
        ndarray, shape (nq,)
            ``[cart_resolution, 2 pi / counts_1, ..., 2 pi / counts_n]`` [m, rad].

        Raises
        ------
        ArgumentError
            ``robot`` is not a robot.
        ShapeError
            ``counts`` has not one entry per joint.
        """
        robot = check_robot(robot)
        n = robot.n_links
        out = np.zeros(robot.nq)
        out[0] = 0.0 if self.cart_resolution is None else self.cart_resolution
        if self.counts is not None:
            counts = self.counts if isinstance(self.counts, tuple) else (self.counts,) * n
            if len(counts) != n:
                raise ShapeError(f"counts has {len(counts)} entries for a robot with {n} joints")
            out[1:] = 2.0 * math.pi / np.asarray(counts, float)
        return out

    def noise_std(self, robot: CartPendulum) -> np.ndarray:
        """Noise std of every reading.

        Parameters
        ----------
        robot : CartPendulum
            The robot (gives the number of readings).

        Returns
        -------
        ndarray, shape (nq,)
            ``[m, rad, ..., rad]``.

        Raises
        ------
        ArgumentError
            ``robot`` is not a robot.
        ShapeError
            ``noise`` is a vector of another length than nq.
        """
        robot = check_robot(robot)
        if isinstance(self.noise, tuple):
            return as_vector("noise", self.noise, robot.nq)
        return np.full(robot.nq, float(self.noise))

    def variance(self, robot: CartPendulum) -> np.ndarray:
        """Variance of each reading's error: quantisation ``step^2 / 12`` plus ``noise^2``.

        Parameters
        ----------
        robot : CartPendulum
            The robot.

        Returns
        -------
        ndarray, shape (nq,)
            ``[m^2, rad^2, ...]``.

        Raises
        ------
        ArgumentError
            ``robot`` is not a robot.
        ShapeError
            ``counts`` or ``noise`` of the wrong length.
        """
        return self.steps(robot) ** 2 / 12.0 + self.noise_std(robot) ** 2

    # ------------------------------------------------------------------ readings
    def exact(self, robot: CartPendulum, x: Any) -> np.ndarray:
        """The unquantised, noise-free reading of a state: cart position and relative joint angles.

        Parameters
        ----------
        robot : CartPendulum
            The robot.
        x : array_like, shape (nx,) or (nq,)
            Absolute state ``[q; v]`` or positions ``q``.

        Returns
        -------
        ndarray, shape (nq,)
            ``[x_c, phi_1, ..., phi_n] = T^-1 (q - phi)`` (``robot.to_relative``).

        Raises
        ------
        ArgumentError
            ``robot`` is not a robot.
        ShapeError, NonFiniteError
            ``x`` of another shape, or not finite.
        """
        robot = check_robot(robot)
        arr = np.asarray(x, dtype=float) if not isinstance(x, str) else None
        nq = robot.nq
        if arr is None or arr.shape not in ((robot.nx,), (nq,)):
            raise ShapeError(f"x must have shape ({robot.nx},) or ({nq},), got {getattr(arr, 'shape', x)!r:.80}")
        return robot.to_relative(arr[:nq])

    def quantize(self, robot: CartPendulum, y: Any) -> np.ndarray:
        """Round readings ``y`` to the encoder grids (nearest grid point; exact sensors pass through).

        Parameters
        ----------
        robot : CartPendulum
            The robot.
        y : array_like, shape (nq,)
            Readings ``[x_c, phi_1..phi_n]``.

        Returns
        -------
        ndarray, shape (nq,)
            ``step * round(y / step)`` where ``step > 0``.

        Raises
        ------
        ArgumentError
            ``robot`` is not a robot.
        ShapeError, NonFiniteError
            ``y`` of the wrong shape or not finite.
        """
        steps = self.steps(robot)
        y = as_vector("y", y, robot.nq)
        return _quantize(y, steps)

    def measure(self, robot: CartPendulum, x: Any) -> np.ndarray:
        """Noise-free quantised reading of a state (no delay): ``quantize(exact(x))``.

        Parameters
        ----------
        robot : CartPendulum
            The robot.
        x : array_like, shape (nx,) or (nq,)
            Absolute state or positions.

        Returns
        -------
        ndarray, shape (nq,)
            ``[x_c, phi_1..phi_n]`` on the encoder grids.

        Raises
        ------
        ArgumentError
            ``robot`` is not a robot.
        ShapeError, NonFiniteError
            ``x`` of the wrong shape or not finite.
        """
        return _quantize(self.exact(robot, x), self.steps(robot))

    def channel(self, robot: CartPendulum) -> SensorChannel:
        """A new stream of readings for one run (own noise generator and delay line).

        Parameters
        ----------
        robot : CartPendulum
            The measured robot (the plant).

        Returns
        -------
        SensorChannel

        Raises
        ------
        ArgumentError
            ``robot`` is not a robot.
        ShapeError
            ``counts`` or ``noise`` of the wrong length for this robot.
        """
        return SensorChannel(self, robot)


def _quantize(y: np.ndarray, steps: np.ndarray) -> np.ndarray:
    out = y.copy()
    on = steps > 0
    out[on] = steps[on] * np.round(y[on] / steps[on])
    return out


#: The rig of docs/rig.md: 4096-count joint encoders, 10 um cart encoder, no noise, one-sample delay.
RIG_SENSORS = Sensors()


class SensorChannel:
    """One run's stream of sensor readings: noise, quantisation and the delay line.

    Parameters
    ----------
    sensors : Sensors
        The sensor description.
    robot : CartPendulum
        The measured robot.

    Raises
    ------
    ArgumentError
        ``robot`` is not a robot, ``sensors`` not a :class:`Sensors`.
    ShapeError
        ``counts`` or ``noise`` of the wrong length.

    Notes
    -----
    :meth:`read` is the fast path of the simulator (no validation of ``x``).
    """

    def __init__(self, sensors: Sensors, robot: CartPendulum) -> None:
        if not isinstance(sensors, Sensors):
            raise ArgumentError(f"sensors must be a Sensors, got {type(sensors).__name__}")
        robot = check_robot(robot)
        self.sensors = sensors
        self.nq = robot.nq
        self._steps = sensors.steps(robot)
        self._on = self._steps > 0
        self._std = sensors.noise_std(robot)
        self._noisy = bool(np.any(self._std > 0))
        self._rng = np.random.default_rng(sensors.seed)
        m = robot.maps
        self._Tinv, self._off = m.Tinv, m.Tinv.dot(m.phi)
        self._line: collections.deque[np.ndarray] = collections.deque(maxlen=sensors.delay + 1)

    def read(self, x: np.ndarray) -> np.ndarray:
        """Take the reading of the true state ``x`` and return the one due now (``delay`` samples old).

        Parameters
        ----------
        x : ndarray, shape (nx,)
            True absolute state (float64, finite; not validated).

        Returns
        -------
        ndarray, shape (nq,)
            The reading ``[x_c, phi_1..phi_n]`` taken ``delay`` samples ago (the
            first reading while fewer samples have been taken).
        """
        y = self._Tinv.dot(x[:self.nq]) - self._off
        if self._noisy:
            y += self._std * self._rng.standard_normal(self.nq)
        on, st = self._on, self._steps
        y[on] = st[on] * np.round(y[on] / st[on])
        line = self._line
        if not line:
            line.extend([y] * line.maxlen)  # type: ignore[operator]
        else:
            line.append(y)
        return line[0]

    def read_many(self, X: np.ndarray) -> np.ndarray:
        """:meth:`read` of the states ``X`` one after the other, at once (the same readings).

        Parameters
        ----------
        X : ndarray, shape (N, nx)
            True absolute states in the order they are read (float64, finite; not validated).

        Returns
        -------
        ndarray, shape (N, nq)
            The reading due at each of them (``delay`` samples old); the channel's noise
            generator and delay line move on as ``N`` calls of :meth:`read` would.
        """
        nq, N = self.nq, len(X)
        if N == 0:
            return np.empty((0, nq))
        # T^-1 is lower bidiagonal with entries +-1: every entry is one rounded difference, the same in any order
        Y = X[:, :nq].dot(self._Tinv.T) - self._off
        if self._noisy:
            Y += self._std * self._rng.standard_normal((N, nq))  # the draws of N calls, in their order
        on, st = self._on, self._steps
        Y[:, on] = st[on] * np.round(Y[:, on] / st[on])
        line = self._line
        before = list(line) if line else [Y[0]] * line.maxlen  # type: ignore[operator]
        out = np.concatenate([np.array(before[1:]).reshape(-1, nq), Y])[:N]
        line.clear()
        line.extend(list(before) + list(Y[-line.maxlen:]))  # type: ignore[operator]
        return out


class DirtyDerivative:
    """Dirty-derivative estimator: positions as read, velocities by filtered finite differences.

    Parameters
    ----------
    robot : CartPendulum
        The robot (maps the readings to absolute angles).
    dt : float
        Sample period [s] (> 0).
    bandwidth : float
        Corner frequency ``w`` of the first-order low-pass [rad/s] (> 0).

    Attributes
    ----------
    x : ndarray, shape (nx,)
        The current estimate (absolute).
    dt, bandwidth : float

    Raises
    ------
    ArgumentError
        ``robot`` is not a robot.
    ParameterError
        ``dt`` or ``bandwidth`` not > 0.
    """

    input = None  # does not use the input

    def __init__(self, robot: CartPendulum, dt: float = 1e-3, bandwidth: float = 60.0) -> None:
        robot = check_robot(robot)
        self.dt = positive("dt", dt)
        self.bandwidth = positive("bandwidth", bandwidth)
        m = robot.maps
        self.nq, self.nx = robot.nq, robot.nx
        self._T, self._phi = m.T, m.phi
        self._gain = self.bandwidth / (1.0 + self.bandwidth * self.dt)
        self._decay = 1.0 / (1.0 + self.bandwidth * self.dt)
        self.x = np.zeros(self.nx)

    def reset(self, x0: Any) -> np.ndarray:
        """Start from the state ``x0``.

        Parameters
        ----------
        x0 : array_like, shape (nx,)
            Initial estimate (absolute).

        Returns
        -------
        ndarray, shape (nx,)
            A copy of ``x0``.

        Raises
        ------
        ShapeError, NonFiniteError
            ``x0`` of the wrong shape or not finite.
        """
        self.x = as_vector("x0", x0, self.nx).copy()
        return self.x.copy()

    def update(self, y: Any, u: float = 0.0) -> np.ndarray:
        """Take the reading ``y`` of this sample.

        Parameters
        ----------
        y : array_like, shape (nq,)
            ``[x_c, phi_1..phi_n]``.
        u : float
            Ignored (the protocol's input of the previous sample).

        Returns
        -------
        ndarray, shape (nx,)
            The estimate ``[T y + phi; v]`` (absolute).

        Raises
        ------
        ShapeError, NonFiniteError
            ``y`` of the wrong shape or not finite.
        """
        y = fast_vector("y", y, self.nq)
        nq = self.nq
        q = self._T.dot(y) + self._phi
        x = self.x
        v = self._decay * x[nq:] + self._gain * (q - x[:nq])
        self.x = np.concatenate([q, v])
        return self.x.copy()
