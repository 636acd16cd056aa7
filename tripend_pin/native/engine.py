"""The compiled chain: closed-form dynamics and DOP853 integrations without a Python call per step.

:class:`ChainEngine` is built once per robot (:func:`engine_for`) from its closed-form
constants (:mod:`tripend_pin.native.closed_form`, checked against the robot's Pinocchio
model) and the library of :mod:`tripend_pin.native.build`.  It evaluates the links'
accelerations and their Jacobian for a given cart acceleration, the whole model for a
given cart force, and integrates the chain driven by a trigonometric cart-acceleration
series (:class:`SeriesInput`) with DOP853 (the step-size control of
:func:`scipy.integrate.solve_ivp`'s DOP853, its dense output for requested times), in
double or in extended (x87, 64-bit mantissa) precision, optionally with the variational
equations.  :func:`engine_for` returns None where the engine cannot serve (no C compiler,
``TRIPEND_NATIVE=0``, a robot the closed form does not reproduce, more than 16 links), and
callers then compute with Pinocchio.

Checked entry, unchecked kernel: :meth:`ChainEngine.integrate` validates its arguments and
returns an :class:`Integration` with ``success``, ``status`` and ``message``.
"""

from __future__ import annotations

import ctypes
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ArgumentError, RepresentationError, ShapeError
from ..model import CartPendulum, check_robot
from .build import engine_library
from .closed_form import ChainConstants, chain_constants

__all__ = ["ChainEngine", "SeriesInput", "Integration", "engine_for", "MODES", "MAX_LINKS", "EXTENDED_RTOL_FLOOR"]

#: The state layouts of :meth:`ChainEngine.integrate`: the links ``[theta, theta']`` (2n), the whole
#: model ``[x_c, theta, x_c', theta']`` (2n + 2), the links with the variational equations
#: ``[y (N = 2n), W (N x (N + k)) row-major]``.
MODES = {"links": 0, "full": 1, "variational": 2}

#: Most links the compiled code takes (its fixed-size scratch).
MAX_LINKS = 16

#: Smallest relative tolerance of an extended-precision integration (100 machine epsilons of the
#: 64-bit mantissa); double precision keeps scipy's floor, 100 epsilons of double.
EXTENDED_RTOL_FLOOR = 100 * 2.0 ** -63
_DOUBLE_RTOL_FLOOR = 100 * float(np.finfo(float).eps)

_MESSAGES = {0: "The solver successfully reached the end of the integration interval.",
             1: "The state exceeded the blow-up bound.", -1: "Required step size is less than spacing between numbers.",
             -2: "The mass matrix became singular.", -3: "Out of memory.", -4: "Invalid sizes."}


@dataclass(frozen=True)
class SeriesInput:
    """A cart-acceleration input ``u(t) = sum_j amp_j trig(omega_j t)`` and its parameter map.

    Attributes
    ----------
    omega : ndarray, shape (K,)
        Angular frequencies [rad/s].
    amp : ndarray, shape (K,)
        Acceleration amplitudes [m/s^2].
    sine : bool
        ``trig`` is ``sin`` (else ``cos``).
    G : ndarray, shape (K, k), optional
        ``d amp / d p`` for the variational equations (None: no parameters).
    """

    omega: np.ndarray
    amp: np.ndarray
    sine: bool
    G: np.ndarray | None = None

    def __post_init__(self) -> None:
        w = np.ascontiguousarray(self.omega, dtype=float).ravel()
        a = np.ascontiguousarray(self.amp, dtype=float).ravel()
        if w.shape != a.shape:
            raise ShapeError(f"omega and amp must have the same length, got {w.size} and {a.size}")
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "amp", a)
        object.__setattr__(self, "sine", bool(self.sine))
        if self.G is not None:
            G = np.ascontiguousarray(self.G, dtype=float)
            if G.ndim != 2 or G.shape[0] != w.size:
                raise ShapeError(f"G must have shape ({w.size}, k), got {G.shape}")
            object.__setattr__(self, "G", G)

    @property
    def n_params(self) -> int:
        """``k``, the number of parameters of ``G`` (0 without)."""
        return 0 if self.G is None else int(self.G.shape[1])

    def __call__(self, t: float) -> float:
        """``u(t)`` [m/s^2].

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float
        """
        trig = np.sin if self.sine else np.cos
        return float(self.amp @ trig(self.omega * t))


@dataclass(frozen=True)
class Integration:
    """Result of :meth:`ChainEngine.integrate` (the fields of scipy's ``OdeResult`` it needs).

    Attributes
    ----------
    t : ndarray, shape (m,)
        The requested output times (``t_eval``), or ``[t1]``.
    y : ndarray, shape (ny, m)
        States at ``t`` (the layout of the mode).
    y_end : ndarray, shape (ny,)
        State where the integration stopped (``t1`` on success).
    success : bool
        The integration reached ``t1``.
    status : int
        0 success, 1 stopped at the blow-up bound, -1 step too small, -2 singular mass matrix.
    message : str
        Human-readable ``status``.
    nfev : int
        Right-hand-side evaluations.
    nsteps : int
        Accepted steps.
    nrejected : int
        Rejected steps.
    """

    t: np.ndarray
    y: np.ndarray
    y_end: np.ndarray
    success: bool
    status: int
    message: str
    nfev: int
    nsteps: int
    nrejected: int


def _ptr(a: np.ndarray | None) -> Any:
    return None if a is None else a.ctypes.data


class ChainEngine:
    """One robot's compiled chain (build with :func:`engine_for`).

    Parameters
    ----------
    constants : ChainConstants
        The closed form's constants (checked against the robot by :func:`chain_constants`).
    library : ctypes.CDLL
        The engine library (:func:`tripend_pin.native.build.engine_library`).

    Attributes
    ----------
    constants : ChainConstants
    n_links : int
    packed : ndarray, shape (6 + 4 n + n^2,)
        The constants as the compiled functions read them (:meth:`ChainConstants.vector`;
        read-only, its address fixed for the engine's life: the compiled pieces of
        :mod:`tripend_pin.native.plant` pass it too).
    mantissa_bits : int
        Of the extended precision (``LDBL_MANT_DIG``: 64 on x86-64, 113 on aarch64 Linux; 53 where
        long double is double).
    """

    def __init__(self, constants: ChainConstants, library: ctypes.CDLL) -> None:
        self.constants = constants
        self.n_links = constants.n_links
        self.packed = np.ascontiguousarray(constants.vector())
        self.packed.flags.writeable = False
        self._Pa = self.packed.ctypes.data  # its address, read once
        self._lib = library
        vp, d, i = ctypes.c_void_p, ctypes.c_double, ctypes.c_int
        self._acc = library.tp_link_acc
        self._acc.argtypes, self._acc.restype = [vp, vp, vp, d, vp], i
        self._jac = library.tp_link_jac
        self._jac.argtypes, self._jac.restype = [vp, vp, vp, d, vp, vp, vp], i
        self._fwd = library.tp_forward_force
        self._fwd.argtypes, self._fwd.restype = [vp, vp, d, vp], i
        self._force = library.tp_cart_force
        self._force.argtypes, self._force.restype = [vp, vp, d, vp], i
        self._batch = library.tp_link_batch
        self._batch.argtypes, self._batch.restype = [vp, i, vp, vp, vp, vp, vp], i
        self._int = library.tp_integrate
        self._int.argtypes = [vp, i, vp, vp, i, i, vp, i, i, d, d, vp, d, d, vp, i, vp, vp, d, vp]
        self._int.restype = i
        self.mantissa_bits = int(library.tp_mantissa_bits())

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (self.constants,))

    # ---- pointwise kernels (unchecked: arrays of the right size and dtype float)
    def link_acceleration(self, eta: np.ndarray, eta_dot: np.ndarray, u: float) -> np.ndarray:
        """Link accelerations for the cart acceleration ``u`` (shapes (n,), float arrays).

        Parameters
        ----------
        eta, eta_dot : ndarray, shape (n,)
            Absolute link angles [rad] and rates [rad/s].
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        ndarray, shape (n,)
            ``theta''`` [rad/s^2].
        """
        th, w = np.ascontiguousarray(eta, float), np.ascontiguousarray(eta_dot, float)
        out = np.empty(self.n_links)
        self._acc(self._Pa, th.ctypes.data, w.ctypes.data, float(u), out.ctypes.data)
        return out

    def link_jacobian(self, eta: np.ndarray, eta_dot: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray,
                                                                                     np.ndarray]:
        """Link accelerations and their derivatives (the layout of ``Kernels.link_jacobian``).

        Parameters
        ----------
        eta, eta_dot : ndarray, shape (n,)
            Absolute link angles [rad] and rates [rad/s].
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        J : ndarray, shape (n, 2n)
            ``d theta'' / d [theta, theta']``.
        acc : ndarray, shape (n,)
            ``theta''``.
        du : ndarray, shape (n,)
            ``d theta'' / d u``.
        """
        n = self.n_links
        th, w = np.ascontiguousarray(eta, float), np.ascontiguousarray(eta_dot, float)
        J, acc, du = np.empty((n, 2 * n)), np.empty(n), np.empty(n)
        self._jac(self._Pa, th.ctypes.data, w.ctypes.data, float(u), acc.ctypes.data, J.ctypes.data,
                  du.ctypes.data)
        return J, acc, du

    def link_batch(self, Y: np.ndarray, U: np.ndarray, jacobians: bool = False) -> tuple[np.ndarray, ...]:
        """:meth:`link_acceleration` (and :meth:`link_jacobian`) at many states in one call.

        Parameters
        ----------
        Y : ndarray, shape (m, 2n)
            Rows ``[theta, theta']``.
        U : ndarray, shape (m,)
            Cart accelerations [m/s^2].
        jacobians : bool, optional
            Also return the Jacobians.

        Returns
        -------
        acc : ndarray, shape (m, n)
        J : ndarray, shape (m, n, 2n)
            Only with ``jacobians``.
        du : ndarray, shape (m, n)
            Only with ``jacobians``.
        """
        n = self.n_links
        YY, UU = np.ascontiguousarray(Y, float), np.ascontiguousarray(U, float)
        m = UU.size
        acc = np.empty((m, n))
        if not jacobians:
            self._batch(self._Pa, m, YY.ctypes.data, UU.ctypes.data, acc.ctypes.data, None, None)
            return (acc,)
        J, du = np.empty((m, n, 2 * n)), np.empty((m, n))
        self._batch(self._Pa, m, YY.ctypes.data, UU.ctypes.data, acc.ctypes.data, J.ctypes.data,
                    du.ctypes.data)
        return acc, J, du

    def forward_force(self, x: np.ndarray, force: float) -> np.ndarray:
        """Accelerations of the whole model under the cart force (report order, absolute angles).

        Parameters
        ----------
        x : ndarray, shape (2 (n + 1),)
            State ``[x_c, theta, x_c', theta']``.
        force : float
            Cart force [N].

        Returns
        -------
        ndarray, shape (n + 1,)
            ``[x_c'', theta'']``.
        """
        xx = np.ascontiguousarray(x, float)
        out = np.empty(self.n_links + 1)
        self._fwd(self._Pa, xx.ctypes.data, float(force), out.ctypes.data)
        return out

    def cart_force(self, x: np.ndarray, u: float) -> float:
        """Cart force realising the cart acceleration ``u`` in state ``x`` [N].

        Parameters
        ----------
        x : ndarray, shape (2 (n + 1),)
            State ``[x_c, theta, x_c', theta']``.
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        float
        """
        xx = np.ascontiguousarray(x, float)
        out = ctypes.c_double()
        self._force(self._Pa, xx.ctypes.data, float(u), ctypes.byref(out))
        return float(out.value)

    # ---- integration (checked entry)
    def state_size(self, mode: str, n_params: int = 0) -> int:
        """Size of the integrated state of ``mode`` (:data:`MODES`).

        Parameters
        ----------
        mode : {"links", "full", "variational"}
        n_params : int, optional
            ``k`` of the variational mode.

        Returns
        -------
        int
        """
        N = 2 * self.n_links
        return {"links": N, "full": N + 2, "variational": N + N * (N + n_params)}[mode]

    def integrate(self, series: SeriesInput, t_span: tuple[float, float], y0: Any, mode: str = "links",
                  rtol: float = 1e-12, atol: float | None = None, t_eval: Any = None, extended: bool = False,
                  blowup: float = 0.0) -> Integration:
        """Integrate the chain driven by ``series`` from ``t_span[0]`` to ``t_span[1]`` (either direction).

        Parameters
        ----------
        series : SeriesInput
            The cart acceleration (with ``G`` for ``mode="variational"``).
        t_span : (float, float)
            ``(t0, t1)`` [s].
        y0 : array_like, shape (ny,)
            Start state in the layout of ``mode``.
        mode : {"links", "full", "variational"}, optional
            State layout (:data:`MODES`).
        rtol : float, optional
            Relative tolerance (default 1e-12); raised to 100 machine epsilons of the precision
            used, as scipy does.
        atol : float, optional
            Absolute tolerance (default ``rtol``).
        t_eval : array_like, shape (m,), optional
            Output times, ordered in the direction of integration, within ``t_span``.
        extended : bool, optional
            Integrate in extended precision (64-bit mantissa on x86-64).
        blowup : float, optional
            Stop (``status`` 1) when ``max |y|`` exceeds it (0: never).

        Returns
        -------
        Integration

        Raises
        ------
        ArgumentError
            An unknown mode, a series of the wrong kind or ``t_eval`` out of order or range.
        ShapeError
            ``y0`` of the wrong size.
        """
        if mode not in MODES:
            raise ArgumentError(f"mode must be one of {sorted(MODES)}, got {mode!r}")
        if not isinstance(series, SeriesInput):
            raise ArgumentError(f"series must be a SeriesInput, got {type(series).__name__}")
        k = series.n_params if mode == "variational" else 0
        ny = self.state_size(mode, k)
        y = np.ascontiguousarray(np.asarray(y0, dtype=float).ravel())
        if y.size != ny:
            raise ShapeError(f"y0 must have {ny} entries for mode {mode!r}, got {y.size}")
        t0, t1 = float(t_span[0]), float(t_span[1])
        floor = EXTENDED_RTOL_FLOOR if extended and self.mantissa_bits > 53 else _DOUBLE_RTOL_FLOOR
        rt = max(float(rtol), floor)
        at = rt if atol is None else float(atol)
        if t_eval is None:
            te, m = None, 0
        else:
            te = np.ascontiguousarray(np.asarray(t_eval, dtype=float).ravel())
            m = te.size
            s = 1.0 if t1 >= t0 else -1.0
            lo, hi = min(t0, t1), max(t0, t1)
            if m and (np.any(s * np.diff(te) < 0) or te.min() < lo or te.max() > hi):
                raise ArgumentError("t_eval must be ordered in the direction of integration and lie within t_span")
        Y = np.empty((max(m, 1), ny))
        end = np.empty(ny)
        stats = (ctypes.c_long * 4)()
        G = series.G if mode == "variational" else None
        status = self._int(self._Pa, series.omega.size, series.omega.ctypes.data, series.amp.ctypes.data,
                           int(series.sine), k, _ptr(G), MODES[mode], int(bool(extended)), t0, t1, y.ctypes.data, rt,
                           at, _ptr(te), m, Y.ctypes.data, end.ctypes.data, float(blowup), stats)
        got = int(stats[3])
        if te is None:
            t_out, y_out = np.array([t1]), end[:, None].copy()
        else:
            t_out, y_out = te[:got].copy(), Y[:got].T.copy()
        return Integration(t=t_out, y=y_out, y_end=end, success=status == 0, status=status,
                           message=_MESSAGES.get(status, f"status {status}"), nfev=int(stats[0]),
                           nsteps=int(stats[1]), nrejected=int(stats[2]))


def _rebuild(constants: ChainConstants) -> ChainEngine | None:
    lib = engine_library()
    return None if lib is None else ChainEngine(constants, lib)


_engines: weakref.WeakKeyDictionary[CartPendulum, ChainEngine | None] = weakref.WeakKeyDictionary()


def engine_for(robot: CartPendulum) -> ChainEngine | None:
    """The compiled chain of ``robot``, or None where it cannot serve (module docstring).

    Built once per robot object (the closed form is checked against the robot's
    Pinocchio model at 16 seeded states) and kept while the robot lives.

    Parameters
    ----------
    robot : CartPendulum

    Returns
    -------
    ChainEngine or None

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    lib = engine_library()
    if lib is None:
        return None
    try:
        return _engines[robot]
    except KeyError:
        pass
    engine: ChainEngine | None
    if robot.n_links > MAX_LINKS:
        engine = None
    else:
        try:
            engine = ChainEngine(chain_constants(robot), lib)
        except RepresentationError:
            engine = None
    _engines[robot] = engine
    return engine
