"""State estimation from position sensors: extended and linear Kalman filters, the dirty derivative.

Every estimator follows one small protocol (:class:`Estimator`):

* ``reset(x0)`` sets the estimate (absolute state, report order, shape (nx,))
  and returns it;
* ``update(y, u)`` takes the reading ``y = [x_c, phi_1, ..., phi_n]`` (cart
  position and *relative* joint angles, the URDF joint coordinates, as
  :class:`~tripend_pin.sensors.Sensors` deliver them) that arrived at this sample,
  and ``u``, the input applied during the previous sample; it returns the
  estimate of the state *at this sample* (absolute angles, shape (nx,)).

``input`` says what ``u`` is: ``"acceleration"`` (the cart acceleration, the
TV-LQR's and the rig's velocity servo's command) or ``"force"`` (the cart
force).  The EKF runs on the model of that input: with ``"force"`` it predicts
through the full force dynamics (eq. 1.6), so the cart acceleration it assumes
is its own model's, as on a rig where only the force command is known.

Extended Kalman filter
----------------------
State: the absolute state ``x``.  Prediction: one second-order Taylor step
``x + dt f + dt^2 / 2 A f`` of the Pinocchio model over ``dt`` with ``u`` held
(the simulator's zero-order hold; one dynamics evaluation and one linearisation,
local error ``O(dt^3)``, far below the process noise at 1 kHz); its Jacobian
``F = I + dt A + (dt A)^2 / 2`` from the analytic ABA derivatives at
the corrected estimate (:meth:`~tripend_pin.kernels.Kernels.linearize_rel` /
``linearize_force_rel``; the neglected terms are ``O((dt |A|)^3)``, 1e-4 of ``F``
at 1 kHz).  Measurement: ``y = T^-1 (q - phi) + noise`` is *linear*
(``H = [T^-1, 0]``), so the correction is exact; readings are multi-turn (never
wrapped), so the innovation is a plain difference.

Delay: with ``delay = d`` the reading of sample ``k`` was taken at ``k - d``.
The filter keeps its estimate at the time of the last reading and the last
``d`` inputs; :meth:`EKF.update` corrects that estimate and returns it
predicted ``d`` steps ahead.  The first step of that prediction (with its
Jacobian) is the next update's prior, so an update costs one step and one
linearisation for ``d <= 1`` (``d - 1`` more steps otherwise).

Tuning (defaults): ``R = diag(Sensors.variance)`` (quantisation ``step^2 / 12``);
``Q`` from white accelerations held over a sample (:func:`process_covariance`)
with std ``accel_std`` = 0.05 m/s^2 on the cart and 3 rad/s^2 on the links
(model errors of a few percent in the parameters on the report's orbit) for
the acceleration input; 1 m/s^2 on the cart with the force input; ``accel_std``
sets both (the rig pipeline uses 1 rad/s^2 on the links of an identified model).

Linear Kalman filter
--------------------
:class:`LinearKF` is the same filter with a fixed linearisation ``(A, B)`` at
one state (default upright rest), discretised exactly (zero-order hold);
deviations from that state take angle errors on the circle.

Dirty derivative
----------------
:class:`~tripend_pin.sensors.DirtyDerivative` (re-exported here) is the
model-free baseline.
"""

from __future__ import annotations

import abc
import collections
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dposv as _posv

from ._validate import as_array, as_vector, fast_number, fast_vector, positive
from .errors import ArgumentError, ControlError, ParameterError
from .model import CartPendulum, check_robot
from .native import TaylorStep, engine_for
from .sensors import DirtyDerivative, Sensors
from .state import wrap_angle_error

__all__ = ["Estimator", "EKF", "LinearKF", "DirtyDerivative", "process_covariance", "INPUTS"]

INPUTS = ("acceleration", "force")
_ACCEL_STD = {"acceleration": (0.05, 3.0), "force": (1.0, 3.0)}  # (cart, links) [m/s^2, rad/s^2]


@runtime_checkable
class Estimator(Protocol):
    """The estimator protocol of :func:`tripend_pin.simulate.simulate`: ``reset(x0)`` and ``update(y, u)``."""

    def reset(self, x0: Any) -> np.ndarray:
        """Set the estimate.

        Parameters
        ----------
        x0 : array_like, shape (nx,)
            Absolute state.

        Returns
        -------
        ndarray, shape (nx,)
            The estimate.
        """
        ...

    def update(self, y: Any, u: float) -> np.ndarray:
        """Take this sample's reading and the previous sample's input.

        Parameters
        ----------
        y : array_like, shape (nq,)
            ``[x_c, phi_1..phi_n]``.
        u : float
            Input applied during the previous sample.

        Returns
        -------
        ndarray, shape (nx,)
            The state estimate at this sample (absolute).
        """
        ...


def process_covariance(dt: float, accel_std: Any) -> np.ndarray:
    """Discrete process covariance of white accelerations held over one sample.

    ``w ~ N(0, diag(s^2))`` held over ``dt`` moves positions by ``dt^2/2 w`` and
    velocities by ``dt w``: ``Q = [[dt^4/4 S, dt^3/2 S], [dt^3/2 S, dt^2 S]]``.

    Parameters
    ----------
    dt : float
        Sample period [s] (> 0).
    accel_std : array_like, shape (nq,)
        Acceleration std per coordinate ``s`` [m/s^2, rad/s^2] (>= 0).

    Returns
    -------
    ndarray, shape (2 nq, 2 nq)

    Raises
    ------
    ParameterError
        ``dt`` not > 0 or a negative std.
    ShapeError, NonFiniteError
        ``accel_std`` not a finite vector.
    """
    dt = positive("dt", dt)
    s = np.asarray(accel_std, dtype=float)
    s = as_vector("accel_std", s, s.size if s.ndim == 1 else -1)
    if np.any(s < 0):
        raise ParameterError(f"accel_std must be >= 0, got {s}")
    S = np.diag(s * s)
    return np.block([[dt**4 / 4 * S, dt**3 / 2 * S], [dt**3 / 2 * S, dt**2 * S]])


class _Kalman(abc.ABC):
    """Shared correction, delay line and settings of the Kalman filters (``_step`` in subclasses)."""

    def __init__(self, robot: CartPendulum, dt: float, input: str, sensors: Sensors | None, Q: Any, R: Any,
                 P0: Any, delay: int | None, accel_std: Any = None) -> None:
        self.robot = check_robot(robot)
        if input not in INPUTS:
            raise ArgumentError(f"input must be 'acceleration' or 'force', got {input!r:.40}")
        if sensors is not None and not isinstance(sensors, Sensors):
            raise ArgumentError(f"sensors must be a Sensors or None, got {type(sensors).__name__}")
        sensors = Sensors() if sensors is None else sensors
        self.dt, self.input = positive("dt", dt), input
        nq, nx = robot.nq, robot.nx
        self.nq, self.nx = nq, nx
        if delay is None:
            delay = sensors.delay
        if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
            raise ParameterError(f"delay must be an integer >= 0, got {delay!r:.40}")
        self.delay = int(delay)
        if accel_std is None:
            cart_s, link_s = _ACCEL_STD[input]
        else:
            pair = as_vector("accel_std", accel_std, 2) if not isinstance(accel_std, str) else None
            if pair is None or np.any(pair < 0):
                raise ParameterError(f"accel_std must be two numbers >= 0 (cart, links), got {accel_std!r:.60}")
            cart_s, link_s = float(pair[0]), float(pair[1])
        self.Q = (process_covariance(self.dt, [cart_s] + [link_s] * robot.n_links) if Q is None
                  else _covariance("Q", Q, nx))
        self.R = np.diag(sensors.variance(robot)) if R is None else _covariance("R", R, nq)
        if np.any(np.linalg.eigvalsh(self.R) <= 0):
            raise ParameterError("R must be positive definite (exact sensors need an explicit R > 0)")
        if P0 is None:
            steps = np.maximum(sensors.steps(robot), 1e-6)
            P0 = np.diag(np.concatenate([steps**2, np.full(nq, 0.05**2)]))
        self.P0 = _covariance("P0", P0, nx)
        m = robot.maps
        self._H = np.hstack([m.Tinv, np.zeros((nq, nq))])
        self._HT = np.ascontiguousarray(self._H.T)
        self._y_off = m.Tinv.dot(m.phi)
        self._I = np.eye(nx)
        self.x = np.zeros(nx)
        self.P = self.P0.copy()
        self._inputs: collections.deque[float] = collections.deque()
        self._next: tuple[np.ndarray, np.ndarray] | None = None
        self._out = self.x

    @abc.abstractmethod
    def _step(self, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """One prediction ``(x_next, F)`` over ``dt`` from ``x`` with input ``u``."""

    def _advance(self, x: np.ndarray, u: float) -> np.ndarray:
        return self._step(x, u)[0]

    def reset(self, x0: Any) -> np.ndarray:
        """Set the estimate to ``x0`` and the covariance to ``P0``; forget past inputs.

        Parameters
        ----------
        x0 : array_like, shape (nx,)
            Initial estimate (absolute state).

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
        self.P = self.P0.copy()
        self._inputs.clear()
        self._next = None
        self._out = self.x
        return self.x.copy()

    def update(self, y: Any, u: float) -> np.ndarray:
        """Predict over the previous sample with ``u``, correct with ``y``, return the estimate at this sample.

        Parameters
        ----------
        y : array_like, shape (nq,)
            Reading ``[x_c, phi_1..phi_n]`` (taken ``delay`` samples ago).
        u : float
            Input applied during the previous sample (cart acceleration [m/s^2],
            or cart force [N] with ``input="force"``).

        Returns
        -------
        ndarray, shape (nx,)
            State estimate at this sample (absolute angles).

        Raises
        ------
        ShapeError, NonFiniteError
            ``y`` of the wrong shape or not finite, ``u`` not a finite number.
        """
        y = fast_vector("y", y, self.nq)
        u = fast_number("u", u)
        inputs = self._inputs
        inputs.append(u)
        P = self.P
        if len(inputs) > self.delay:  # the reading is one sample newer than the estimate: predict
            u_old = inputs.popleft()
            nxt = self._next if self._next is not None else self._step(self.x, u_old)
            x, F = nxt
            P = F.dot(P).dot(F.T)
            P += self.Q
        else:
            x = self.x
        # correction (linear measurement y = H x - y_off)
        PHt = P.dot(self._HT)
        S = self._H.dot(PHt)
        S += self.R
        KT = _solve_spd(S, PHt.T)  # the gain, transposed (nq, nx)
        innovation = y + self._y_off
        innovation -= self._H.dot(x)
        x = x + innovation.dot(KT)
        P = P - PHt.dot(KT)
        P += P.T  # keep P symmetric (numpy buffers the overlapping operands)
        P *= 0.5
        self.P = P
        self.x = x
        # prediction to this sample (the first step is the next update's prior)
        if inputs:
            self._next = self._step(x, inputs[0])
            out = self._next[0]
            for j in range(1, len(inputs)):
                out = self._advance(out, inputs[j])
        else:
            self._next = None
            out = x
        self._out = out
        return out.copy()

    def transition(self, x: Any, u: float) -> tuple[np.ndarray, np.ndarray]:
        """The filter's prediction step: one step of the model and its Jacobian.

        Parameters
        ----------
        x : array_like, shape (nx,)
            Absolute state.
        u : float
            Input held over the step (see ``input``).

        Returns
        -------
        x_next : ndarray, shape (nx,)
            State after ``dt``.
        F : ndarray, shape (nx, nx)
            Its Jacobian: :class:`EKF`: ``I + dt A + (dt A)^2 / 2``, ``A`` the analytic
            Jacobian at ``(x, u)``; :class:`LinearKF`: ``Ad``.

        Raises
        ------
        ShapeError, NonFiniteError
            ``x`` of the wrong shape or not finite, ``u`` not a finite number.
        """
        return self._step(as_vector("x", x, self.nx).copy(), fast_number("u", u))

    @property
    def estimate(self) -> np.ndarray:
        """The last estimate returned (at the current sample), shape (nx,)."""
        return self._out.copy()


def _solve_spd(S: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``S^-1 B`` for a symmetric positive definite ``S`` (LAPACK ``posv``: no checks, little overhead)."""
    c, X, info = _posv(S, B)
    if info != 0:
        raise ControlError(f"innovation covariance is not positive definite (LAPACK posv info {info}); "
                           "the filter diverged")
    return X


def _covariance(name: str, value: Any, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if not isinstance(value, str) else value
    if isinstance(arr, np.ndarray) and arr.ndim == 1:
        arr = np.diag(as_vector(name, arr, n))
    M = as_array(name, arr, (n, n))
    if not np.allclose(M, M.T, rtol=1e-10, atol=1e-14 * max(1.0, float(np.max(np.abs(M))))):
        raise ParameterError(f"{name} must be symmetric")
    if np.min(np.linalg.eigvalsh(M)) < -1e-12 * max(1.0, float(np.max(np.abs(M)))):
        raise ParameterError(f"{name} must be positive semidefinite")
    return M.copy()


class EKF(_Kalman):
    """Discrete extended Kalman filter on the Pinocchio model (see the module docstring).

    Parameters
    ----------
    robot : CartPendulum
        The filter's model (the nominal robot, not the plant).
    dt : float
        Sample period [s] (> 0).  Default 1 ms.
    input : {"acceleration", "force"}
        What ``u`` of :meth:`update` is (cart acceleration or cart force).
    sensors : Sensors or None
        The sensors read (default :class:`~tripend_pin.sensors.Sensors` ``()``: 4096
        counts, 10 um, one-sample delay); give the default ``R`` and ``delay``.
    Q : array_like, shape (nx, nx) or (nx,), optional
        Process covariance per sample (a vector is a diagonal); default from
        :func:`process_covariance` with ``accel_std`` (module docstring).
    R : array_like, shape (nq, nq) or (nq,), optional
        Measurement covariance; default ``diag(sensors.variance(robot))``.
    P0 : array_like, shape (nx, nx) or (nx,), optional
        Covariance after :meth:`reset`; default ``diag(step^2, 0.05^2)``.
    delay : int or None
        Age of the readings in samples; default ``sensors.delay``.
    accel_std : array_like, shape (2,), optional
        ``(cart, links)`` std of the default ``Q``'s white accelerations [m/s^2, rad/s^2]
        (ignored when ``Q`` is given); default (0.05, 3) with the acceleration input,
        (1, 3) with the force input.  A model identified to 0.1 % (docs/rig.md) takes
        ``(0.05, 1)``.

    Attributes
    ----------
    x : ndarray, shape (nx,)
        Corrected estimate at the time of the last reading (``delay`` samples old).
    P : ndarray, shape (nx, nx)
        Its covariance.
    Q, R, P0 : ndarray
        The tuning.
    dt : float
    input : str
    delay : int

    Raises
    ------
    ArgumentError
        ``robot`` not a robot, an unknown ``input``, ``sensors`` not a Sensors.
    ParameterError
        ``dt`` not > 0, a negative delay, a covariance not symmetric PSD (``R`` not PD).
    ShapeError, NonFiniteError
        A covariance of the wrong shape or not finite.
    """

    def __init__(self, robot: CartPendulum, dt: float = 1e-3, *, input: str = "acceleration",
                 sensors: Sensors | None = None, Q: Any = None, R: Any = None, P0: Any = None,
                 delay: int | None = None, accel_std: Any = None) -> None:
        super().__init__(robot, dt, input, sensors, Q, R, P0, delay, accel_std)
        self._ker = robot.kernels()
        m = robot.maps
        self._Tinv, self._T, self._phi, self._maps = m.Tinv, m.T, m.phi, m
        # the step compiled (the closed form's Jacobian) where the native engine serves the model
        engine = engine_for(robot) if input == "acceleration" else None
        self._taylor = None if engine is None else TaylorStep(engine, self.dt)

    def _step(self, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        if self._taylor is not None:
            return self._taylor(x, u)
        nq, h, ker = self.nq, self.dt, self._ker
        q, v = self._Tinv.dot(x[:nq] - self._phi), self._Tinv.dot(x[nq:])
        tr = self._maps.friction(v)
        if self.input == "force":
            a = ker.acceleration_force(q, v, u)
            tr[0] += u
            A = ker.linearize_force_rel(q, v, tr)[0]
        else:  # the force realising u, then eliminate the cart row: A = A_f - B_f A_f[cart] / B_f[cart]
            a, tau = ker.acceleration_cart(q, v, u)
            tr[0] += tau
            A, Bf = ker.linearize_force_rel(q, v, tr)
            b = Bf[:, 0]
            A -= np.multiply.outer(b / b.item(nq), A[nq])
        f = np.empty(self.nx)
        f[:nq] = x[nq:]
        self._T.dot(a, f[nq:])
        if self.input != "force":
            f[nq] = u
        hA = h * A
        # second-order Taylor step (u held): x + h f + h^2/2 A f; its Jacobian I + hA + (hA)^2 / 2
        out = hA.dot(f)
        out *= 0.5
        out += f
        out *= h
        out += x
        F = hA.dot(hA)
        F *= 0.5
        F += hA
        F += self._I
        return out, F

class LinearKF(_Kalman):
    """Kalman filter with one fixed linearisation (default: upright rest), exact zero-order-hold discretisation.

    Parameters
    ----------
    robot : CartPendulum
        The filter's model.
    dt : float
        Sample period [s] (> 0).
    input : {"acceleration", "force"}
        What ``u`` of :meth:`update` is.
    sensors : Sensors or None
        As for :class:`EKF`.
    Q, R, P0 : array_like, optional
        As for :class:`EKF`.
    delay : int or None
        As for :class:`EKF`.
    x_ref : array_like, shape (nx,), optional
        Linearisation state; default ``robot.upright_state()``.
    u_ref : float
        Input at the linearisation point.
    accel_std : array_like, shape (2,), optional
        As for :class:`EKF`.

    Attributes
    ----------
    x, P, Q, R, P0 : ndarray
        As for :class:`EKF`.
    Ad : ndarray, shape (nx, nx)
    Bd : ndarray, shape (nx,)
        The discrete model ``x+ - x = (Ad - I) e + Bd (u - u_ref)``, ``e = x - x_ref``
        with the angle errors wrapped.

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError
        As for :class:`EKF`, and for ``x_ref`` / ``u_ref``.
    """

    def __init__(self, robot: CartPendulum, dt: float = 1e-3, *, input: str = "acceleration",
                 sensors: Sensors | None = None, Q: Any = None, R: Any = None, P0: Any = None,
                 delay: int | None = None, x_ref: Any = None, u_ref: float = 0.0, accel_std: Any = None) -> None:
        super().__init__(robot, dt, input, sensors, Q, R, P0, delay, accel_std)
        self.x_ref = robot.upright_state() if x_ref is None else as_vector("x_ref", x_ref, self.nx).copy()
        self.u_ref = fast_number("u_ref", u_ref)
        if input == "force":
            A, B = robot.linearize_force(self.x_ref, self.u_ref)
        else:
            A, B = robot.linearize(self.x_ref, self.u_ref)
        nx = self.nx
        M = np.zeros((nx + 1, nx + 1))
        M[:nx, :nx], M[:nx, nx:] = A * self.dt, B * self.dt
        E = scipy.linalg.expm(M)
        self.Ad, self.Bd = E[:nx, :nx], E[:nx, nx].copy()
        self._AdI = self.Ad - np.eye(nx)
        self._n_links = robot.n_links

    def _step(self, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        e = wrap_angle_error(x - self.x_ref, self._n_links)
        return x + self._AdI.dot(e) + self.Bd * (u - self.u_ref), self.Ad

