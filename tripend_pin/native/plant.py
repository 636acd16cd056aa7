"""The closed loop's compiled pieces: the plant's RK4 steps, the TV-LQR law, the CEIC's equilibria.

* :class:`PlantStep` integrates a robot's whole model with classical RK4 while the command is
  held (the sample-and-hold of :func:`tripend_pin.simulate.simulate`): the cart force, or the
  cart acceleration the links follow; with a held generalised force (process noise) and the
  simulator's guards;
* :class:`ScheduleLaw` evaluates the feedback law of a
  :class:`~tripend_pin.control.schedule.GainSchedule` with the same floating-point operations as
  :meth:`~tripend_pin.control.schedule.GainSchedule.acceleration` (the same result, bit for bit),
  and the cart force realising it on the controller's model;
* :class:`CascadeKernels` solves a balance equilibrium of the CEIC cascade by Newton's method
  (the iterates of :class:`~tripend_pin.control.bem.BEMSolver`'s, in absolute angles) and gives
  the top link's response to the cart force (the force of the top level);
* :class:`TaylorStep` is the prediction of :class:`~tripend_pin.estimation.EKF` with the cart
  acceleration held: the second-order Taylor step and its Jacobian.

Each is built from a :class:`~tripend_pin.native.engine.ChainEngine` (:func:`engine_for`), keeps
preallocated buffers and the addresses of its arrays, and costs about a microsecond a call.  They
are unchecked kernels: arrays are float64, C-contiguous and of the documented shapes; scalars are
Python floats and ints.  Every state is the report's ``x = [x_c, theta, x_c', theta']`` (absolute
angles) and every generalised force is in the same absolute coordinates: a force ``tr`` in
Pinocchio's relative joint coordinates is ``maps.TinvT @ tr`` here (forces transform with the
inverse transpose of the velocity map, :mod:`tripend_pin.coordinates`).
"""

from __future__ import annotations

import ctypes
import math
import threading
from typing import Any

import numpy as np

from ..errors import ArgumentError
from .build import build_failure, engine_library
from .engine import ChainEngine

__all__ = ["PlantStep", "ScheduleLaw", "CascadeKernels", "TaylorStep", "PLANT_INPUTS", "GUARD_CODES"]

#: The command kinds of :class:`PlantStep` and their codes in the compiled function.
PLANT_INPUTS = {"force": 0, "acceleration": 1}

#: Return codes of :meth:`PlantStep.run` for a guard that fired, and the simulator's event kinds.
GUARD_CODES = {1: "nonfinite", 2: "runaway", 3: "track_end"}

_VP, _D, _I = ctypes.c_void_p, ctypes.c_double, ctypes.c_int


def _function(name: str, argtypes: list[Any]) -> Any:
    """The engine library's function ``name`` with its argument types (ArgumentError without a library)."""
    lib = engine_library()
    if lib is None:
        raise ArgumentError(f"the native engine is not available: {build_failure() or 'no library'}")
    fn = getattr(lib, name)
    fn.argtypes, fn.restype = argtypes, _I
    return fn


def _rebuilt(cls: type, args: tuple[Any, ...], needs_engine: bool = True) -> Any:
    """Unpickling: ``cls(*args)``, or None in a process without the engine (``args[0]``, unpickled as None)."""
    if engine_library() is None or (needs_engine and args[0] is None):
        return None
    return cls(*args)


def _constants(engine: ChainEngine) -> np.ndarray:
    """The engine's packed constants (kept by the caller, so that their address stays valid)."""
    return engine.packed


class PlantStep:
    """RK4 steps of one robot's whole model with the command held (compiled).

    Parameters
    ----------
    engine : ChainEngine
        The robot's compiled chain (:func:`~tripend_pin.native.engine.engine_for`).
    input : {"force", "acceleration"}, optional
        The held command: the cart force [N] (the whole model, report eq. 1.6), or the cart
        acceleration [m/s^2] imposed as an ideal cart motion (the links' internal dynamics,
        eqs. 2.4-2.7; the force realising it is reported).
    guard : (float, float), optional
        ``(runaway_speed, x_max)``: :meth:`run` reports an end state that is not finite, has a
        velocity component above ``runaway_speed`` or ``|x_c| > x_max`` (:data:`GUARD_CODES`);
        None (default) checks nothing.

    Raises
    ------
    ArgumentError
        ``engine`` is not a ChainEngine, an unknown ``input``, no engine library.

    Attributes
    ----------
    engine : ChainEngine
    input : str
    nq, nx : int
        ``n_links + 1`` and ``2 nq``.
    x : ndarray, shape (nx,)
        Start state of :meth:`step` (write into it).
    x_out : ndarray, shape (nx,)
        End state of :meth:`step`.
    ext : ndarray, shape (nq,)
        Held generalised force of :meth:`step` with ``ext=True`` [N, N m], absolute coordinates.
    a_first : ndarray, shape (nq + 1,)
        After every call: the accelerations ``[x_c'', theta'']`` at the start state and the cart
        force there (the command itself for the force input).

    Notes
    -----
    The steps are those of :func:`tripend_pin.simulate.simulate`'s RK4 in its second-order form,
    ``q+ = q + h v + h^2/6 (a1 + a2 + a3)``, ``v+ = v + h/6 (a1 + 2 a2 + 2 a3 + a4)``; that one
    integrates Pinocchio's relative coordinates, a constant linear map of these, so the two agree
    to round-off.  With the force input the accelerations solve ``M a + b = e_0 F + ext``; with the
    acceleration input ``x_c'' = u`` and the link rows of the same equations give ``theta''``.

    Examples
    --------
    >>> from tripend_pin import CartPendulum
    >>> from tripend_pin.native import engine_for
    >>> robot = CartPendulum.default()
    >>> engine = engine_for(robot)
    >>> if engine is not None:
    ...     step = PlantStep(engine)
    ...     step.x[:] = robot.upright_state()
    ...     status = step.step(0.0, 1e-3, 10)
    ...     assert status == 0 and abs(step.x_out).max() < 1e-12
    """

    def __init__(self, engine: ChainEngine, input: str = "force", guard: tuple[float, float] | None = None) -> None:
        if not isinstance(engine, ChainEngine):
            raise ArgumentError(f"engine must be a ChainEngine, got {type(engine).__name__}")
        if input not in PLANT_INPUTS:
            raise ArgumentError(f"input must be 'force' or 'acceleration', got {input!r:.40}")
        self.engine, self.input = engine, input
        self.nq = engine.n_links + 1
        self.nx = 2 * self.nq
        self.x, self.x_out = np.zeros(self.nx), np.zeros(self.nx)
        self.ext, self.a_first = np.zeros(self.nq), np.zeros(self.nq + 1)
        self._guard = None if guard is None else np.array([float(guard[0]), float(guard[1])])
        self._fn = _function("tp_plant_steps", [_VP, _VP, _I, _D, _VP, _D, _I, _VP, _VP, _VP])
        self._constants = _constants(engine)
        self._P = self._constants.ctypes.data
        self._kind = PLANT_INPUTS[input]
        self._g = None if self._guard is None else self._guard.ctypes.data
        self._xa, self._xo, self._ea = self.x.ctypes.data, self.x_out.ctypes.data, self.ext.ctypes.data
        self._af = self.a_first.ctypes.data

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its engine and settings: the copy gets buffers of its own."""
        guard = None if self._guard is None else tuple(self._guard.tolist())
        return (_rebuilt, (PlantStep, (self.engine, self.input, guard)))

    def run(self, x_address: int, command: float, ext_address: int | None, h: float, steps: int,
            out_address: int) -> int:
        """``steps`` RK4 steps from the state at ``x_address`` into ``out_address`` (raw addresses).

        The loop's entry: the addresses of float64 arrays that stay alive during the call
        (``array.ctypes.data``, computed once), so that a call costs about a microsecond.

        Parameters
        ----------
        x_address : int
            Address of the start state, shape (nx,).
        command : float
            The held cart force [N] or cart acceleration [m/s^2] (:attr:`input`).
        ext_address : int or None
            Address of the held generalised force, shape (nq,), absolute coordinates; None: none.
        h : float
            Step [s].
        steps : int
            Number of steps (0: only :attr:`a_first`; the end state is the start state).
        out_address : int
            Address of the end state, shape (nx,) (may be the start state's).

        Returns
        -------
        int
            0; a guard's code (:data:`GUARD_CODES`); -1 when a stage's mass matrix is singular
            (a state with NaN or inf: the end state is NaN).
        """
        return self._fn(self._P, x_address, self._kind, command, ext_address, h, steps, out_address, self._af,
                        self._g)

    def step(self, command: float, h: float, steps: int, ext: bool = False) -> int:
        """``steps`` RK4 steps from :attr:`x` into :attr:`x_out`.

        Parameters
        ----------
        command : float
            The held cart force [N] or cart acceleration [m/s^2].
        h : float
            Step [s].
        steps : int
            Number of steps (>= 0).
        ext : bool, optional
            Apply the held generalised force :attr:`ext`.

        Returns
        -------
        int
            As :meth:`run`.
        """
        return self._fn(self._P, self._xa, self._kind, command, self._ea if ext else None, h, steps, self._xo,
                        self._af, self._g)

    def accelerations(self, x: np.ndarray, command: float, ext: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """Accelerations ``[x_c'', theta'']`` and the cart force in the state ``x`` under the command.

        Parameters
        ----------
        x : ndarray, shape (nx,)
            State (absolute angles).
        command : float
            Cart force [N] or cart acceleration [m/s^2].
        ext : ndarray, shape (nq,), optional
            Generalised force, absolute coordinates.

        Returns
        -------
        a : ndarray, shape (nq,)
        force : float
            The cart force [N] (``command`` for the force input).
        """
        self.x[:] = x
        if ext is not None:
            self.ext[:] = ext
        self.step(float(command), 0.0, 0, ext is not None)
        return self.a_first[:self.nq].copy(), float(self.a_first[self.nq])


class ScheduleLaw:
    """The TV-LQR feedback law of a gain schedule, compiled (and the model's cart force for it).

    Parameters
    ----------
    coefficients : ndarray, shape (M - 1, 4, 2 nx + 1)
        The schedule's cubic table (:attr:`~tripend_pin.control.schedule.CubicTable.coefficients`:
        columns ``[x*, u*, K]``, highest power first).
    step : float
        Its grid step [s].
    n_links : int
    t_start, duration : float
        The schedule's time rule (:class:`~tripend_pin.control.schedule.GainSchedule`).
    periodic : bool
    offset : ndarray, shape (nx,)
        Change of the reference over one period.
    engine : ChainEngine, optional
        The controller's model, for :meth:`force` (None: :meth:`force` is unavailable).

    Raises
    ------
    ArgumentError
        No engine library (:func:`~tripend_pin.native.build.engine_library` is None), a table of
        another shape, an engine of another number of links.

    Notes
    -----
    :meth:`acceleration` performs
    :meth:`~tripend_pin.control.schedule.GainSchedule.acceleration`'s operations in its order
    (table time, the interval's cubic ``((s^3 c0 + s^2 c1) + s c2) + c3``, the wrapped errors, the
    products summed left to right), compiled without contractions into fused multiply-adds, so
    the two agree bit for bit (tests/test_native_plant.py checks it).  :meth:`force` adds the
    engine's :meth:`~tripend_pin.native.engine.ChainEngine.cart_force` (the same function).
    A law may be shared between threads (each has its own buffers); :class:`PlantStep` and
    :class:`CascadeKernels` may not.
    """

    def __init__(self, coefficients: np.ndarray, step: float, n_links: int, t_start: float, duration: float,
                 periodic: bool, offset: np.ndarray, engine: ChainEngine | None = None) -> None:
        nx = 2 * (int(n_links) + 1)
        table = np.ascontiguousarray(coefficients, dtype=float)
        if table.ndim != 3 or table.shape[1:] != (4, 2 * nx + 1) or table.shape[0] < 1:
            raise ArgumentError(f"coefficients must have shape (M - 1, 4, {2 * nx + 1}), got {table.shape}")
        if engine is not None and engine.n_links != n_links:
            raise ArgumentError(f"the engine has {engine.n_links} links, the schedule {n_links}")
        self.n_links, self.nx = int(n_links), nx
        self._init = (coefficients, step, n_links, t_start, duration, periodic, offset, engine)
        self._table = table
        self._offset = np.ascontiguousarray(offset, dtype=float).copy()
        self._spec = np.array([float(step), float(t_start), float(duration), 1.0 if periodic else 0.0,
                               float(table.shape[0] - 1), float(n_links)])
        self._fn = _function("tp_schedule_law", [_VP, _VP, _VP, _VP, _D, _VP, _VP])
        self.engine = engine
        self._args = (self._spec.ctypes.data, table.ctypes.data, self._offset.ctypes.data)
        self._constants = None if engine is None else _constants(engine)
        self._P = None if self._constants is None else self._constants.ctypes.data
        self._local = threading.local()  # each thread's state and result buffers: the law is shareable

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its arguments."""
        return (_rebuilt, (ScheduleLaw, self._init, False))

    def _buffers(self) -> tuple[np.ndarray, int, np.ndarray, int]:
        try:
            return self._local.buffers
        except AttributeError:
            x, out = np.zeros(self.nx), np.zeros(2)
            self._local.buffers = (x, x.ctypes.data, out, out.ctypes.data)
            return self._local.buffers

    def acceleration(self, t: float, x: np.ndarray) -> float:
        """The law ``u*(t) - K(t) wrap(x - x*(t))`` [m/s^2].

        Parameters
        ----------
        t : float
            Controller time [s].
        x : ndarray, shape (nx,)
            State (absolute angles).

        Returns
        -------
        float
        """
        xb, xa, out, oa = self._buffers()
        xb[...] = x
        a = self._args
        self._fn(a[0], a[1], a[2], None, t, xa, oa)
        return out.item(0)

    def force(self, t: float, x: np.ndarray) -> float:
        """The cart force [N] realising :meth:`acceleration` on the engine's model.

        Parameters
        ----------
        t : float
            Controller time [s].
        x : ndarray, shape (nx,)
            State (absolute angles).

        Returns
        -------
        float
            NaN when the model's mass matrix is singular at ``x`` (a state with NaN or inf).

        Raises
        ------
        ArgumentError
            The law was built without an engine.
        """
        if self._P is None:
            raise ArgumentError("this ScheduleLaw has no engine: build it with the controller's ChainEngine")
        xb, xa, out, oa = self._buffers()
        xb[...] = x
        a = self._args
        if self._fn(a[0], a[1], a[2], self._P, t, xa, oa):
            return math.nan
        return out.item(1)


class CascadeKernels:
    """The CEIC's compiled kernels on the controller's model: Newton on a balance equilibrium, the top level.

    Parameters
    ----------
    engine : ChainEngine
        The controller's model.

    Raises
    ------
    ArgumentError
        ``engine`` is not a ChainEngine, or no engine library.

    Attributes
    ----------
    engine : ChainEngine
    nq : int
    y : ndarray, shape (nq,)
        The last solution of :meth:`newton` (``(a[:i], tau, q[i+1:])``).
    residual : float
        Its ``max |F|`` (NaN when the equations were not finite).

    Notes
    -----
    The equations are :class:`~tripend_pin.control.bem.BEMSolver`'s (the model's mass matrix,
    bias, gravity and damping, no Coulomb friction) in absolute angles, their Jacobian in closed
    form; Newton's steps are invariant under the solver's change to relative angles, so both take
    the same iterates up to round-off.
    """

    def __init__(self, engine: ChainEngine) -> None:
        if not isinstance(engine, ChainEngine):
            raise ArgumentError(f"engine must be a ChainEngine, got {type(engine).__name__}")
        self.engine = engine
        nq = engine.n_links + 1
        self.nq = nq
        self._y0, self.y, self._q, self._v = np.zeros(nq), np.zeros(nq), np.zeros(nq), np.zeros(nq)
        self._x, self._res, self._top = np.zeros(2 * nq), np.zeros(1), np.zeros(2)
        self.residual = math.nan
        self._newton = _function("tp_bem_newton", [_VP, _I, _VP, _VP, _VP, _D, _D, _I, _VP, _VP])
        self._top_fn = _function("tp_top_response", [_VP, _VP, _VP])
        self._constants = _constants(engine)
        self._P = self._constants.ctypes.data
        self._a = tuple(a.ctypes.data for a in (self._y0, self._q, self._v, self.y, self._res, self._x, self._top))

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its engine: the copy gets buffers of its own (None in a process without the engine)."""
        return (_rebuilt, (CascadeKernels, (self.engine,)))

    def newton(self, level: int, y0: list[float], q: np.ndarray, v: np.ndarray, w: float, tol: float,
               max_iter: int) -> int:
        """Newton's method on the balance equilibrium of ``level`` from ``y0`` (:attr:`y` gets the result).

        Parameters
        ----------
        level : int
            Cascade level ``i`` (0 .. n_links - 1).
        y0 : list of float, length nq
            Start ``(a[:i], tau, q[i+1:])``.
        q, v : ndarray, shape (nq,)
            Present configuration and velocity (absolute angles).
        w : float
            Virtual acceleration of ``q_level``.
        tol : float
            Stop when ``max |F| <= tol``.
        max_iter : int
            Most Newton steps.

        Returns
        -------
        int
            The iterations (0: ``y0`` already solves it), or -1 when Newton did not converge.
        """
        a = self._a
        self._y0[:] = y0
        self._q[...] = q
        self._v[...] = v
        it = self._newton(self._P, level, a[0], a[1], a[2], w, tol, max_iter, a[3], a[4])
        self.residual = self._res.item(0)
        return it

    def top_response(self, x: np.ndarray) -> tuple[float, float]:
        """The top link's acceleration as an affine function of the cart force: ``theta_n'' = a_free + b tau``.

        Parameters
        ----------
        x : ndarray, shape (2 nq,)
            State (absolute angles).

        Returns
        -------
        a_free : float
            ``theta_n''`` at zero cart force [rad/s^2] (with the model's damping and Coulomb friction).
        b : float
            ``d theta_n'' / d tau`` [rad/(N s^2)] (NaN with ``a_free`` when the state is not finite).
        """
        a = self._a
        self._x[...] = x
        if self._top_fn(self._P, a[5], a[6]):
            return math.nan, math.nan
        return self._top.item(0), self._top.item(1)


class TaylorStep:
    """The EKF's prediction over ``dt`` with the cart acceleration held, compiled.

    Parameters
    ----------
    engine : ChainEngine
        The estimator's model.
    dt : float
        Step [s].

    Raises
    ------
    ArgumentError
        ``engine`` is not a ChainEngine, or no engine library.

    Attributes
    ----------
    engine : ChainEngine
    dt : float

    Notes
    -----
    With ``f = [v, u, theta'']`` (the links' accelerations at the held ``u``) and
    ``A = df/dx`` (their Jacobian in closed form), :meth:`__call__` returns
    ``x + dt f + dt^2 / 2 A f`` and ``F = I + dt A + (dt A)^2 / 2``, the operations of
    :class:`~tripend_pin.estimation.EKF`'s step on Pinocchio's derivatives (the same up to round-off).
    """

    def __init__(self, engine: ChainEngine, dt: float) -> None:
        if not isinstance(engine, ChainEngine):
            raise ArgumentError(f"engine must be a ChainEngine, got {type(engine).__name__}")
        self.engine, self.dt = engine, float(dt)
        nx = 2 * (engine.n_links + 1)
        self._fn = _function("tp_taylor_step", [_VP, _VP, _D, _D, _VP, _VP])
        self._constants = _constants(engine)
        self._P = self._constants.ctypes.data
        self._x, self._out, self._F = np.zeros(nx), np.zeros(nx), np.zeros((nx, nx))
        self._a = (self._x.ctypes.data, self._out.ctypes.data, self._F.ctypes.data)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its engine and step (None in a process without the engine)."""
        return (_rebuilt, (TaylorStep, (self.engine, self.dt)))

    def __call__(self, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """The step from ``x`` with the cart acceleration ``u`` held.

        Parameters
        ----------
        x : ndarray, shape (nx,)
            State (absolute angles).
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        x_next : ndarray, shape (nx,)
            NaN when the model's mass matrix is singular at ``x`` (a state with NaN or inf).
        F : ndarray, shape (nx, nx)
            The step's Jacobian (NaN likewise).
        """
        a = self._a
        self._x[...] = x
        if self._fn(self._P, a[0], u, self.dt, a[1], a[2]):
            self._out.fill(math.nan)
            self._F.fill(math.nan)
        return self._out.copy(), self._F.copy()
