"""Parameter identification of the links from a measured record (excitation, least squares, record files).

A rig with a cart servo measures the cart position and the relative joint angles
(the URDF joint coordinates ``y = [x_c, phi_1, ..., phi_n]``) while it applies a
cart acceleration ``u``.  With the cart motion imposed, the link rows of the
equations of motion (relative coordinates, where the joint torques are the joint
friction only) read

    Y_links(q, v, a) pi = -d * v_links,

with ``Y`` Pinocchio's joint-torque regressor (``pin.computeJointTorqueRegressor``,
``rnea(q, v, a) = Y pi``) and ``pi`` the inertial parameters of the links.

What the link rows can see
--------------------------
In a planar chain the mass of link ``k`` acts on the joints below it like a point
mass at the distal joint of link ``k - 1``, and on the lowest link's own joint not
at all; so the link rows depend on the masses only through the regrouped *base
parameters*, per link ``j`` (``M_j = m_{j+1} + ... + m_n`` the mass above it):

    h_j = m_j a_j + l_j M_j        first moment about joint j [kg m],
    I_j = J_j + m_j a_j^2 + l_j^2 M_j   inertia about joint j [kg m^2],
    d_j                            joint viscous friction [N m s/rad],

and the equations are homogeneous in them (no force or torque is measured).  The
record determines these ``3 n`` numbers up to one common factor, and the link
accelerations of a model depend on nothing else.  The individual masses and the
common factor need ``n + 1`` values from elsewhere; the convention here
(:class:`IdentificationSettings`): the link **masses** ``m`` are given (weighed;
by default the robot's) and the **scale** is fixed by the centre-of-mass distance
``a`` of one link, ``anchor_link`` (balanced on an edge; by default the robot's value
of the top link).  Everything else (the other ``a``, every ``J`` and ``d``) is
identified, with confidence intervals.

Method
------
Positions are smoothed and differentiated by a Savitzky-Golay filter (degree
``polyorder`` over ``window`` seconds, :func:`scipy.signal.savgol_filter`); the cart
acceleration is the second derivative of the measured cart position by the same
filter (``cart_acceleration="measured"``) or the applied ``u`` smoothed by it
(``"input"``).  Samples within one window of the record ends are dropped and the
rest taken every ``stride`` samples (the covariance is inflated by the number of
correlated rows per half window, as the residuals of smoothed signals are correlated).
The anchor's base parameter moves to the right-hand side; the others follow from
least squares with the link rows weighted by the inverse residual spread of a first pass.  Their covariance
``s^2 (A^T W A)^-1`` is propagated (linearised) to ``a, J, d``.

Record files
------------
CSV with a header ``t,u,x_c,phi_1,...,phi_n`` (s, m/s^2, m, rad; relative joint
angles), one sample a row, uniformly sampled (:func:`read_record`, :func:`write_record`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.signal import savgol_filter
from scipy.stats import norm

from ._io import atomic_write_text
from ._validate import as_count, positive
from .errors import ArgumentError, IdentificationError, ParameterError
from .model import CartPendulum, check_robot
from .parameters import Parameters
from .simulate import SimulationResult, simulate

__all__ = ["ExcitationSettings", "Excitation", "excitation", "IdentificationSettings", "Identification",
           "identify", "identification", "Record", "read_record", "write_record", "record_of"]

_MIN_SAMPLES = 200  # fewer samples than this cannot fill the filter windows and the regression


# ============================================================================ excitation
@dataclasses.dataclass(frozen=True)
class ExcitationSettings:
    """Settings of :func:`excitation`.

    Attributes
    ----------
    f_min, f_max : float
        Frequency band of the multisine [Hz]; ``f_max`` None: 1.6 times the highest
        natural frequency of the hanging robot.
    n_freqs : int
        Number of sines (log-spaced over the band, random phases from ``seed``).
    ramp : float
        Length of the smooth (C2) fade-in and fade-out of the multisine [s].
    settle : float
        Length of the final segment [s] in which correction pulses bring the links to rest.
    max_angle : float
        Largest deviation of a link from hanging [rad] the amplitude is scaled to.
    margin : float
        Fraction of each cart limit (track, speed, acceleration, force) the excitation may use.
    seed : int
        Seed of the phases.
    rate : float
        Control rate [Hz] of the simulations that check and tune the excitation.
    """

    f_min: float = 0.25
    f_max: float | None = None
    n_freqs: int = 10
    ramp: float = 3.0
    settle: float = 4.0
    max_angle: float = 1.0
    margin: float = 0.8
    seed: int = 0
    rate: float = 1000.0


def _smoothstep(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """C2 ramp ``6 s^5 - 15 s^4 + 10 s^3`` on [0, 1] (clipped) and its first two derivatives in ``s``."""
    s = np.clip(s, 0.0, 1.0)
    return (s**3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2, 60 * s * (1 - s) * (1 - 2 * s))


class Excitation:
    """A cart-acceleration excitation from hanging rest to hanging rest (made by :func:`excitation`).

    The cart position is ``x_c(t) = w(t) s(t) + sum_k c_k b_k(t)``: a multisine ``s``
    under a C2 window ``w`` (zero with two derivatives at both ends), plus ``2 n``
    correction pulses ``b_k`` in the final ``settle`` seconds (``sin^4`` bumps times
    sines at the natural frequencies) that bring the links to rest.  The command is
    its exact second derivative, so the cart starts and ends at rest at ``x_c = 0``.

    Parameters
    ----------
    duration : float
        Length [s].
    freqs, amps, phases : ndarray, shape (F,)
        Multisine frequencies [Hz], cart-position amplitudes [m], phases [rad].
    ramp : float
        Fade-in/fade-out length of the multisine [s].
    settle : float
        Length of the correction segment at the end [s].
    modes : ndarray, shape (n,)
        Frequencies of the correction pulses [Hz].
    coeffs : ndarray, shape (2 n,)
        Cart-position amplitudes of the correction pulses [m].

    Attributes
    ----------
    duration : float
    end_state : ndarray, shape (nx,) or None
        Robot state at ``duration`` in the check simulation (set by :func:`excitation`).
    peaks : dict
        Peak ``|x_c|, |x_c'|, |u|, |force|`` and link deviation from hanging in that simulation.
    """

    def __init__(self, duration: float, freqs: np.ndarray, amps: np.ndarray, phases: np.ndarray, ramp: float,
                 settle: float, modes: np.ndarray, coeffs: np.ndarray) -> None:
        self.duration = float(duration)
        self.freqs, self.amps = np.asarray(freqs, float), np.asarray(amps, float)
        self.phases = np.asarray(phases, float)
        self.ramp, self.settle = float(ramp), float(settle)
        self.modes, self.coeffs = np.asarray(modes, float), np.asarray(coeffs, float)
        self.end_state: np.ndarray | None = None
        self._table: np.ndarray | None = None
        self._table_size = int(math.floor(self.duration * 1000.0 + 1e-6)) + 1
        self.peaks: dict[str, float] = {}

    def multisine(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The windowed multisine part of the cart path and its first two derivatives.

        Parameters
        ----------
        t : ndarray, shape (N,)
            Times [s].

        Returns
        -------
        x, xd, xdd : ndarray, shape (N,)
            Position [m], velocity [m/s], acceleration [m/s^2] (0 after ``duration - settle``).
        """
        end = self.duration - self.settle
        w = 2 * np.pi * self.freqs
        arg = np.outer(t, w) + self.phases
        s0 = np.sin(arg) @ self.amps
        s1 = np.cos(arg) @ (self.amps * w)
        s2 = -np.sin(arg) @ (self.amps * w * w)
        up, up1, up2 = _smoothstep(t / self.ramp)
        dn, dn1, dn2 = _smoothstep((end - t) / self.ramp)
        r = self.ramp
        win, win1, win2 = up * dn, (up1 * dn - up * dn1) / r, (up2 * dn - 2 * up1 * dn1 + up * dn2) / r**2
        inside = (t >= 0) & (t <= end)
        return (inside * win * s0, inside * (win1 * s0 + win * s1), inside * (win2 * s0 + 2 * win1 * s1 + win * s2))

    def pulses(self, t: np.ndarray) -> np.ndarray:
        """Second derivatives of the unit correction pulses.

        Parameters
        ----------
        t : ndarray, shape (N,)
            Times [s].

        Returns
        -------
        ndarray, shape (N, 2 n)
            ``b_k''(t)`` (the command is ``multisine(t)[2] + pulses(t) @ coeffs``).
        """
        t0 = self.duration - self.settle
        tau = np.clip((t - t0) / self.settle, 0.0, 1.0)[:, None]
        c, s = np.cos(np.pi * tau), np.sin(np.pi * tau)
        p = np.pi / self.settle
        g, g1, g2 = s**4, 4 * s**3 * c * p, (12 * s * s * c * c - 4 * s**4) * p * p
        w = 2 * np.pi * np.concatenate([self.modes, self.modes])[None, :]
        arg = w * (t - t0)[:, None]
        sc = np.where(np.arange(w.shape[1]) < len(self.modes), 1.0, 0.0)[None, :]
        f0 = sc * np.sin(arg) + (1 - sc) * np.cos(arg)
        f1 = w * (sc * np.cos(arg) - (1 - sc) * np.sin(arg))
        f2 = -w * w * f0
        return g2 * f0 + 2 * g1 * f1 + g * f2

    def accelerations(self, t: Any) -> np.ndarray:
        """Cart accelerations at times ``t``.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times [s]; 0 outside ``[0, duration]``.

        Returns
        -------
        ndarray, shape (N,)
            Cart acceleration [m/s^2].
        """
        t = np.atleast_1d(np.asarray(t, float))
        out = self.multisine(t)[2] + self.pulses(t) @ self.coeffs
        return np.where((t >= 0) & (t <= self.duration), out, 0.0)

    def control(self, t: float) -> float:
        """Cart acceleration [m/s^2] at time ``t`` [s] (0 outside ``[0, duration]``).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float
        """
        k = t * 1000.0
        i = round(k)
        if abs(k - i) < 1e-6 and 0 <= i < self._table_size:  # the 1 kHz grid (simulations): a look-up
            if self._table is None:
                self._table = self.accelerations(np.arange(self._table_size) / 1000.0)
            return float(self._table[i])
        return float(self.accelerations([t])[0])

    def acceleration(self, t: float, x: Any) -> float:
        """Controller protocol of :func:`tripend_pin.simulate.simulate` (``input="acceleration"``): :meth:`control`.

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like, shape (nx,)
            State (unused: the excitation is open loop).

        Returns
        -------
        float
        """
        return self.control(t)

    @property
    def t(self) -> np.ndarray:
        """Sample times at 1 kHz over the excitation, shape (N,)."""
        return np.linspace(0.0, self.duration, int(round(self.duration * 1000)) + 1)

    @property
    def u(self) -> np.ndarray:
        """Cart acceleration at :attr:`t`, shape (N,)."""
        return self.accelerations(self.t)

    def __repr__(self) -> str:
        return f"Excitation(duration={self.duration:g} s, {len(self.freqs)} sines {self.freqs.min():.2f}-" \
               f"{self.freqs.max():.2f} Hz, peaks={ {k: round(v, 3) for k, v in self.peaks.items()} })"


def _hanging_modes(robot: CartPendulum) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Natural frequencies [Hz] (n,) and the linearisation ``(A, B)`` at hanging rest."""
    A, B = robot.linearize(robot.hanging_state(), 0.0)
    freqs = np.sort(np.abs(np.linalg.eigvals(A).imag))[::2][1:] / (2 * np.pi)  # pairs; drop the cart's zero
    return freqs[-robot.n_links:], A, B


def _end_response(A: np.ndarray, B: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """Final state of ``x' = A x + B u`` from 0 under zero-order-held columns of ``u`` (N, k): shape (nx, k)."""
    from scipy.linalg import expm

    nx = A.shape[0]
    E = expm(np.block([[A, B], [np.zeros((1, nx + 1))]]) * dt)
    Ad, Bd = E[:nx, :nx], E[:nx, nx:]
    x = np.zeros((nx, u.shape[1]))
    for row in u:
        x = Ad @ x + Bd @ row[None, :]
    return x


def _check_run(robot: CartPendulum, exc: Excitation, rate: float) -> SimulationResult:
    return simulate(robot, exc, robot.hanging_state(), exc.duration, rate=rate, input="acceleration")


def excitation(robot: CartPendulum, duration: float = 20.0, settings: ExcitationSettings | None = None) -> Excitation:
    """A safe identification excitation of the hanging robot: from hanging rest to hanging rest.

    A log-spaced multisine in the cart position over the robot's natural-frequency
    band, faded in and out, its amplitude scaled (by simulating ``robot``) until the
    links swing up to ``max_angle`` from hanging or a cart limit reaches ``margin`` of
    its value; correction pulses in the last ``settle`` seconds, found by Newton steps
    on the simulated end state (Jacobian of the linearised hanging model), stop the links.

    Parameters
    ----------
    robot : CartPendulum
        The nominal model (natural frequencies, limits, check simulations).
    duration : float, optional
        Length [s], at least ``ramp`` twice plus ``settle`` plus 2 s.
    settings : ExcitationSettings, optional
        Band, amplitude and margins (defaults: :class:`ExcitationSettings`).

    Returns
    -------
    Excitation
        With ``end_state`` and ``peaks`` of the check simulation on ``robot``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a robot, ``settings`` not an :class:`ExcitationSettings`.
    ParameterError
        A non-positive duration or setting, a duration too short for the ramps, an empty band.
    """
    check_robot(robot)
    s = ExcitationSettings() if settings is None else settings
    if not isinstance(s, ExcitationSettings):
        raise ArgumentError(f"settings must be an ExcitationSettings, got {type(s).__name__}")
    duration = positive("duration", duration)
    for name in ("f_min", "ramp", "settle", "max_angle", "margin", "rate"):
        positive(name, getattr(s, name))
    n_freqs = as_count("n_freqs", s.n_freqs, 1)
    if duration < 2 * s.ramp + s.settle + 2.0:
        raise ParameterError(f"duration must be >= 2 ramp + settle + 2 s = {2 * s.ramp + s.settle + 2.0:g} s, "
                             f"got {duration:g}")
    modes, A, B = _hanging_modes(robot)
    f_max = 1.6 * float(modes.max()) if s.f_max is None else positive("f_max", s.f_max)
    if f_max <= s.f_min:
        raise ParameterError(f"f_max must be > f_min = {s.f_min:g} Hz, got {f_max:g}")
    rng = np.random.default_rng(s.seed)
    freqs = np.geomspace(s.f_min, f_max, n_freqs)
    phases = rng.uniform(0, 2 * np.pi, n_freqs)
    amps0 = 1.0 / (2 * np.pi * freqs) ** 1.5  # a falling position spectrum: comparable accelerations and angles
    prm = robot.parameters
    nq, dt = robot.nq, 1.0 / s.rate
    tt = np.arange(0.0, duration, dt)
    z = np.zeros(2 * robot.n_links)
    G = _end_response(A, B, Excitation(duration, freqs, amps0, phases, s.ramp, s.settle, modes, z).pulses(tt), dt)
    G = np.delete(G, [0, nq], axis=0)  # the links' end state per pulse (the cart ends at rest by construction)
    base = Excitation(duration, freqs, amps0, phases, s.ramp, s.settle, modes, z)
    x_pk, v_pk, u_pk = (float(np.abs(c).max()) for c in base.multisine(tt))
    cap = s.margin * min(prm.x_max / x_pk, prm.v_max / v_pk, prm.u_max / u_pk)  # the cart limits, analytically
    scale = 0.3 * cap
    for _ in range(6):  # amplitude: links up to max_angle, force within margin (roughly linear in the scale)
        exc = Excitation(duration, freqs, amps0 * scale, phases, s.ramp, s.settle, modes, z)
        res = _check_run(robot, exc, s.rate)
        dev = float(np.abs(res.x[:, 1:nq] + np.pi).max()) if res.success else math.inf
        f_pk = float(np.abs(res.force).max()) if res.success else math.inf
        ratio = min(s.max_angle / dev, s.margin * prm.f_max / f_pk, cap / scale)
        if 0.95 <= ratio <= 1.0 or (ratio > 1.0 and scale >= 0.999 * cap):
            break
        scale = min(scale * min(max(ratio, 0.3), 2.0) * (0.98 if ratio < 1 else 1.0), cap)
    e = np.delete(res.x[-1] - robot.hanging_state(), [0, nq])
    for _ in range(8):  # damped Newton steps on the links' end state (Jacobian of the linearised hanging model)
        if not res.success or np.abs(e).max() < 1e-4:
            break
        step = np.linalg.lstsq(G, e, rcond=None)[0]
        for frac in (1.0, 0.5, 0.25, 0.125):
            trial = Excitation(duration, freqs, amps0 * scale, phases, s.ramp, s.settle, modes,
                               exc.coeffs - frac * step)
            res_t = _check_run(robot, trial, s.rate)
            e_t = np.delete(res_t.x[-1] - robot.hanging_state(), [0, nq])
            if res_t.success and np.linalg.norm(e_t) < np.linalg.norm(e):
                exc, res, e = trial, res_t, e_t
                break
        else:
            break
    assert res is not None
    exc.end_state = res.x[-1].copy()
    exc.peaks = {"x_c": float(np.abs(res.x[:, 0]).max()), "v_c": float(np.abs(res.x[:, nq]).max()),
                 "u": float(np.abs(res.u).max()), "force": float(np.abs(res.force).max()),
                 "angle": float(np.abs(res.x[:, 1:nq] + np.pi).max())}
    return exc


# ============================================================================ identification
@dataclasses.dataclass(frozen=True)
class IdentificationSettings:
    """Settings of :func:`identification` (the scale convention and the differentiator).

    Attributes
    ----------
    masses : tuple of float or None
        Link masses [kg] (weighed); None takes the robot's.  The link rows cannot see them.
    anchor_link : int
        Link (0-based, negative counts from the top) whose centre-of-mass distance fixes
        the overall scale.
    anchor_com : float or None
        That link's ``a`` [m] (balanced on an edge); None takes the robot's.
    window : float
        Savitzky-Golay window [s] (rounded to an odd number of samples).
    polyorder : int
        Savitzky-Golay polynomial degree, 3 to 5 (the second derivative is used; higher
        degrees are numerically unreliable over long windows).
    stride : int or None
        Take every ``stride``-th sample into the regression; None: a thirtieth of a window.
        The covariance is inflated by ``(window / 2) / stride`` (the residuals of smoothed
        signals are correlated over about half a window).
    cart_acceleration : {"measured", "input"}
        Cart acceleration from the measured cart position (same filter as the links), or
        the applied ``u`` (smoothed by the filter).
    confidence : float
        Confidence level of the intervals (normal quantile of the standard errors).
    max_condition : float
        Largest condition number of the column-scaled regressor accepted (unexciting data above).
    """

    masses: tuple[float, ...] | None = None
    anchor_link: int = -1
    anchor_com: float | None = None
    window: float = 0.2
    polyorder: int = 4
    stride: int | None = None
    cart_acceleration: str = "measured"
    confidence: float = 0.95
    max_condition: float = 1e6


@dataclasses.dataclass(frozen=True)
class Identification:
    """Result of :func:`identification`.

    Attributes
    ----------
    parameters : Parameters
        The identified set: ``l``, the cart values, ``g`` and limits from the robot, ``m``
        and the anchor's ``a`` as given, the other ``a``, all ``J`` and ``d`` identified.
    intervals : dict of str to ndarray, shape (n,)
        Half-widths of the ``confidence`` intervals of ``a``, ``J``, ``d`` (0 for given values).
    std : dict of str to ndarray, shape (n,)
        Standard errors of ``a``, ``J``, ``d`` (0 for given values).
    base : ndarray, shape (3 n,)
        Base parameters ``[h_1..h_n, I_1..I_n, d_1..d_n]`` (module docstring).
    base_std : ndarray, shape (3 n,)
        Their standard errors (0 for the anchor).
    residual : float
        RMS of the link-row residuals relative to the RMS of the link-row torque terms.
    condition : float
        Condition number of the column-scaled regressor.
    samples : int
        Samples used in the regression.
    adjusted : tuple of str
        Estimates moved onto a bound within their interval (e.g. ``"d[3]"`` slightly negative -> 0).
    """

    parameters: Parameters
    intervals: dict[str, np.ndarray]
    std: dict[str, np.ndarray]
    base: np.ndarray
    base_std: np.ndarray
    residual: float
    condition: float
    samples: int
    adjusted: tuple[str, ...] = ()

    def table(self) -> str:
        """A plain-text table of the identified link parameters with their intervals.

        Returns
        -------
        str
        """
        p = self.parameters
        lines = [f"{'link':>4} {'m [kg]':>9} {'a [m]':>18} {'J [kg m^2]':>22} {'d [N m s/rad]':>22}"]
        for i in range(p.n_links):
            iv = {k: v[i] for k, v in self.intervals.items()}
            lines.append(f"{i + 1:>4} {p.m[i]:9.4f} {p.a[i]:9.4f} +-{iv['a']:<6.4f} "
                         f"{p.J[i]:11.5f} +-{iv['J']:<7.5f} {p.d[i]:11.5f} +-{iv['d']:<7.5f}")
        lines.append(f"residual {self.residual:.2e}, condition {self.condition:.3g}, {self.samples} samples")
        return "\n".join(lines)


def _uniform(t: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The record on a uniform grid (linear interpolation when the sampling jitters)."""
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.abs(dt - h).max() <= 1e-6 * h + 1e-12:
        return t, cols
    grid = t[0] + h * np.arange(int(math.floor((t[-1] - t[0]) / h + 1e-9)) + 1)
    return grid, np.column_stack([np.interp(grid, t, c) for c in cols.T])


def _check_record(robot: CartPendulum, t: Any, y: Any, u: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    nq = robot.nq
    try:
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        u = np.asarray(u, dtype=float)
    except (TypeError, ValueError) as exc:
        raise IdentificationError(f"record must be numeric: {exc}") from exc
    if y.ndim != 2 or y.shape[1] != nq:
        raise IdentificationError(f"y must have {nq} columns [x_c, phi_1..phi_{robot.n_links}] (shape (N, {nq})), "
                                  f"got shape {y.shape}")
    if t.ndim != 1 or u.ndim != 1 or not (len(t) == len(u) == len(y)):
        raise IdentificationError(f"t, u and y must have one row per sample, got shapes {t.shape}, {u.shape}, "
                                  f"{y.shape}")
    for name, arr in (("t", t), ("u", u), ("y", y)):
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.argwhere(bad)[0][0])
            raise IdentificationError(f"record contains NaN or inf in {name} (first at sample {row})")
    if len(t) < _MIN_SAMPLES:
        raise IdentificationError(f"record too short: {len(t)} samples, at least {_MIN_SAMPLES} needed")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise IdentificationError(f"time must increase strictly: t[{k + 1}] = {t[k + 1]:.6g} <= t[{k}] = {t[k]:.6g}")
    return t, y, u


def _settings(robot: CartPendulum, s: IdentificationSettings) -> tuple[np.ndarray, int, float]:
    n = robot.n_links
    if not isinstance(s, IdentificationSettings):
        raise ArgumentError(f"settings must be an IdentificationSettings, got {type(s).__name__}")
    if s.cart_acceleration not in ("measured", "input"):
        raise ArgumentError(f"cart_acceleration must be 'measured' or 'input', got {s.cart_acceleration!r}")
    masses = np.asarray(robot.parameters.m if s.masses is None else s.masses, float)
    if masses.shape != (n,) or not np.all(np.isfinite(masses)) or np.any(masses <= 0):
        raise ParameterError(f"masses must be {n} positive numbers, got {s.masses!r:.80}")
    if not isinstance(s.anchor_link, int) or not -n <= s.anchor_link < n:
        raise ParameterError(f"anchor_link must be an integer in [-{n}, {n - 1}], got {s.anchor_link!r}")
    k = s.anchor_link % n
    a_k = robot.parameters.a[k] if s.anchor_com is None else float(s.anchor_com)
    if not 0.0 <= a_k <= robot.parameters.l[k]:
        raise ParameterError(f"anchor_com must lie in [0, l] = [0, {robot.parameters.l[k]}], got {a_k}")
    for name in ("window", "confidence", "max_condition"):
        positive(name, getattr(s, name))
    if not s.confidence < 1.0:
        raise ParameterError(f"confidence must be < 1, got {s.confidence}")
    if as_count("polyorder", s.polyorder, 3) > 5:
        raise ParameterError(f"polyorder must be 3, 4 or 5, got {s.polyorder}")
    if s.stride is not None:
        as_count("stride", s.stride, 1)
    return masses, k, a_k


def identification(robot: CartPendulum, t: Any, y: Any, u: Any,
                   settings: IdentificationSettings | None = None) -> Identification:
    """Identify the link parameters from a measured record (the full result; :func:`identify` returns the set).

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot: lengths, joint coordinates of ``y``, cart values, limits, and
        the masses and anchor of the scale convention unless ``settings`` gives them.
    t : array_like, shape (N,)
        Sample times [s], strictly increasing (resampled when not uniform).
    y : array_like, shape (N, nq)
        Measured ``[x_c, phi_1..phi_n]``: cart position [m] and the robot's URDF joint
        angles [rad] (relative; unwrapped here).
    u : array_like, shape (N,)
        Applied cart acceleration [m/s^2].
    settings : IdentificationSettings, optional
        Scale convention and differentiator (defaults: :class:`IdentificationSettings`).

    Returns
    -------
    Identification

    Raises
    ------
    ArgumentError
        ``robot`` is not a robot, or a wrong kind of setting.
    ParameterError
        A bad setting (masses, anchor, window).
    IdentificationError
        A wrong column count, NaN or inf, non-monotone time, a record too short for the
        filter window, a rank-deficient regressor (unexciting data), or estimates that are
        not physically consistent (``a`` outside ``[0, l]``, ``J <= 0`` or ``d < 0`` beyond
        their intervals).
    """
    check_robot(robot)
    s = IdentificationSettings() if settings is None else settings
    masses, anchor, a_anchor = _settings(robot, s)
    t, y, u = _check_record(robot, t, y, u)
    t, cols = _uniform(t, np.column_stack([y, u]))
    n, nq, prm = robot.n_links, robot.nq, robot.parameters
    h = float(t[1] - t[0])
    win = max(int(round(s.window / h)) | 1, s.polyorder + 2 | 1)
    if len(t) < 3 * win:
        raise IdentificationError(f"record too short: {len(t)} samples, the filter window of {win} samples "
                                  f"needs at least {3 * win}")
    # the record in the generated model's joint coordinates (through the absolute angles)
    gen = CartPendulum.from_parameters(prm)
    yr = cols[:, :nq].copy()
    yr[:, 1:] = np.unwrap(yr[:, 1:], axis=0)
    q_abs = yr @ robot.maps.T.T + robot.maps.phi
    qr = (q_abs - gen.maps.phi) @ gen.maps.Tinv.T
    Q, V, Acc = (savgol_filter(qr, win, s.polyorder, deriv=k, delta=h, axis=0) for k in (0, 1, 2))
    if s.cart_acceleration == "input":
        Acc[:, 0] = savgol_filter(cols[:, nq], win, s.polyorder)
    stride = max(1, win // 30) if s.stride is None else s.stride
    idx = np.arange(win, len(t) - win, stride)
    model, data = gen.model, gen.model.createData()
    # link rows of the regressor, regrouped to the base parameters [h, I] (module docstring)
    rows_h = np.empty((len(idx), n, n))
    rows_I = np.empty((len(idx), n, n))
    jh, jI = 10 * np.arange(1, n + 1) + 3, 10 * np.arange(1, n + 1) + 6
    for r, i in enumerate(idx):
        Y = pin.computeJointTorqueRegressor(model, data, Q[i], V[i], Acc[i])[1:]
        rows_h[r], rows_I[r] = Y[:, jh], Y[:, jI]
    Vl = V[idx, 1:]
    Phi = np.concatenate([rows_h, rows_I, np.einsum("rj,jk->rjk", Vl, np.eye(n))], axis=2)  # (R, n, 3n)
    l = np.asarray(prm.l)
    M_up = np.concatenate([np.cumsum(masses[::-1])[::-1][1:], [0.0]])  # mass above each link
    h_anchor = masses[anchor] * a_anchor + l[anchor] * M_up[anchor]
    free = [c for c in range(3 * n) if c != anchor]
    A_all = Phi.reshape(-1, 3 * n)
    rhs = -A_all[:, anchor] * h_anchor
    A = A_all[:, free]
    col = np.linalg.norm(A, axis=0)
    if np.any(col == 0) or not np.isfinite(col).all():
        raise IdentificationError("record not exciting enough: the regressor has zero columns (no link motion?)")
    sv = np.linalg.svd(A / col, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if cond > s.max_condition:
        raise IdentificationError(f"record not exciting enough: rank-deficient regressor (condition number "
                                  f"{cond:.3g} > {s.max_condition:.3g}); excite all links (see excitation())")
    theta = np.linalg.lstsq(A / col, rhs, rcond=None)[0] / col
    # second pass: each link row weighted by the inverse spread of its residual
    res_rows = (A @ theta - rhs).reshape(-1, n)
    sigma = np.sqrt(np.mean(res_rows**2, axis=0)) + 1e-300
    w = np.tile(1.0 / sigma, len(idx))
    Aw, bw = A * w[:, None], rhs * w
    theta = np.linalg.lstsq(Aw / col, bw, rcond=None)[0] / col
    r = Aw @ theta - bw
    dof = max(len(bw) - len(free), 1)
    cov = float(r @ r) / dof * np.linalg.inv(Aw.T @ Aw) * max(1.0, (win // 2) / stride)
    base = np.insert(theta, anchor, h_anchor)
    cov_full = np.zeros((3 * n, 3 * n))
    cov_full[np.ix_(free, free)] = cov
    torque_scale = math.sqrt(float(np.mean(rhs**2)) + float(np.mean((A * theta) ** 2)))
    residual = float(np.sqrt(np.mean((A @ theta - rhs) ** 2)) / torque_scale)
    return _physical(robot, base, cov_full, masses, anchor, a_anchor, s.confidence,
                     dict(residual=residual, condition=cond, samples=len(idx)))


def _physical(robot: CartPendulum, base: np.ndarray, cov: np.ndarray, masses: np.ndarray, anchor: int,
              a_anchor: float, confidence: float, stats: dict[str, Any]) -> Identification:
    """Masses, centres of mass, inertias and friction from the base parameters (with checks and intervals)."""
    prm = robot.parameters
    n = robot.n_links
    l = np.asarray(prm.l)
    M_up = np.concatenate([np.cumsum(masses[::-1])[::-1][1:], [0.0]])
    hb, Ib, d = base[:n], base[n:2 * n], base[2 * n:]
    a = (hb - l * M_up) / masses
    a[anchor] = a_anchor
    J = Ib - l * l * M_up - masses * a * a
    # Jacobian of (a, J, d) in the base parameters
    G = np.zeros((3 * n, 3 * n))
    for j in range(n):
        G[j, j] = 1.0 / masses[j]
        G[n + j, n + j] = 1.0
        G[n + j, j] = -2.0 * a[j]
        G[2 * n + j, 2 * n + j] = 1.0
    std = np.sqrt(np.maximum(np.diag(G @ cov @ G.T), 0.0))
    z = float(norm.ppf(0.5 + confidence / 2))
    half = z * std
    adjusted = []
    for j in range(n):
        name = f"link {j + 1}"
        if not 0.0 <= a[j] <= l[j]:
            bound = 0.0 if a[j] < 0 else l[j]
            if abs(a[j] - bound) > half[j]:
                raise IdentificationError(f"physically impossible estimate: centre of mass of {name} a = {a[j]:.4g} m "
                                          f"outside [0, l = {l[j]:.4g}] (+-{half[j]:.2g}); check masses, anchor "
                                          f"and the record")
            a[j] = bound
            adjusted.append(f"a[{j + 1}]")
        if J[j] <= 0:
            raise IdentificationError(f"physically impossible estimate: inertia of {name} J = {J[j]:.4g} kg m^2 <= 0 "
                                      f"(+-{half[n + j]:.2g}); check masses, anchor and the record")
        if d[j] < 0:
            if -d[j] > half[2 * n + j]:
                raise IdentificationError(f"physically impossible estimate: friction of {name} d = {d[j]:.4g} "
                                          f"N m s/rad < 0 (+-{half[2 * n + j]:.2g})")
            d[j] = 0.0
            adjusted.append(f"d[{j + 1}]")
    try:
        params = prm.replace(m=tuple(masses), a=tuple(a), J=tuple(J), d=tuple(d), name="identified")
    except ParameterError as exc:
        raise IdentificationError(f"physically impossible estimate: {exc}") from exc
    zero_a = np.arange(n) == anchor
    std_a = np.where(zero_a, 0.0, std[:n])
    stds = {"a": std_a, "J": std[n:2 * n], "d": std[2 * n:]}
    base_std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return Identification(parameters=params, intervals={k: z * v for k, v in stds.items()}, std=stds, base=base,
                          base_std=base_std, adjusted=tuple(adjusted), **stats)


def identify(robot: CartPendulum, t: Any, y: Any, u: Any, settings: IdentificationSettings | None = None) -> Parameters:
    """Identify the link parameters from a measured record: :func:`identification` ``.parameters``.

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot (see :func:`identification`).
    t : array_like, shape (N,)
        Sample times [s].
    y : array_like, shape (N, nq)
        Measured cart position and relative joint angles.
    u : array_like, shape (N,)
        Applied cart acceleration [m/s^2].
    settings : IdentificationSettings, optional
        Scale convention and differentiator.

    Returns
    -------
    Parameters
        Named ``"identified"``.

    Raises
    ------
    ArgumentError, ParameterError, IdentificationError
        As :func:`identification`.
    """
    return identification(robot, t, y, u, settings).parameters


# ============================================================================ record files
@dataclasses.dataclass(frozen=True)
class Record:
    """A measured record (what :func:`read_record` returns and :func:`identification` takes).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    u : ndarray, shape (N,)
        Applied cart acceleration [m/s^2].
    y : ndarray, shape (N, nq)
        Cart position [m] and relative joint angles [rad].
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray

    @property
    def n_links(self) -> int:
        """Number of links (joint-angle columns)."""
        return int(self.y.shape[1]) - 1


def _header(n_links: int) -> list[str]:
    return ["t", "u", "x_c", *[f"phi_{i + 1}" for i in range(n_links)]]


def record_of(result: SimulationResult, robot: CartPendulum) -> Record:
    """The record a rig would log during a simulation: ``t``, applied ``u``, ``[x_c, phi]`` (exact, unquantised).

    Parameters
    ----------
    result : SimulationResult
        A run of :func:`tripend_pin.simulate.simulate` (``input="acceleration"``) on ``robot``.
    robot : CartPendulum
        The simulated plant (its URDF joint coordinates are ``phi``).

    Returns
    -------
    Record

    Raises
    ------
    ArgumentError
        ``robot`` is not a robot or ``result`` not a :class:`~tripend_pin.simulate.SimulationResult`.
    """
    check_robot(robot)
    if not isinstance(result, SimulationResult):
        raise ArgumentError(f"result must be a SimulationResult, got {type(result).__name__}")
    nq = robot.nq
    y = (result.x[:, :nq] - robot.maps.phi) @ robot.maps.Tinv.T
    return Record(t=result.t.copy(), u=result.u.copy(), y=y)


def write_record(path: str | os.PathLike, t: Any, u: Any, y: Any) -> str:
    """Write a record as CSV (header ``t,u,x_c,phi_1..phi_n``), atomically.

    Parameters
    ----------
    path : str or path-like
        Target file.
    t : array_like, shape (N,)
        Times [s].
    u : array_like, shape (N,)
        Cart accelerations [m/s^2].
    y : array_like, shape (N, n + 1)
        Cart position [m] and relative joint angles [rad].

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    IdentificationError
        Arrays of inconsistent lengths or with fewer than 2 columns in ``y``.
    """
    t, u, y = np.asarray(t, float), np.asarray(u, float), np.asarray(y, float)
    if y.ndim != 2 or y.shape[1] < 2 or t.shape != (len(y),) or u.shape != (len(y),):
        raise IdentificationError(f"t (N,), u (N,) and y (N, n + 1) expected, got {t.shape}, {u.shape}, {y.shape}")
    buf = io.StringIO()
    buf.write(",".join(_header(y.shape[1] - 1)) + "\n")
    np.savetxt(buf, np.column_stack([t, u, y]), delimiter=",", fmt="%.10g")
    atomic_write_text(path, buf.getvalue())
    return os.fspath(path)


def read_record(path: str | os.PathLike, robot: CartPendulum | None = None) -> Record:
    """Read a CSV record written by :func:`write_record` (or a rig logging the same columns).

    Parameters
    ----------
    path : str or path-like
        CSV file with the header ``t,u,x_c,phi_1,...,phi_n``.
    robot : CartPendulum, optional
        When given, the record must have its number of links.

    Returns
    -------
    Record

    Raises
    ------
    IdentificationError
        Unreadable file, a wrong header, a wrong column count in a row or for ``robot``,
        non-numbers, NaN or inf, non-monotone time, fewer than 200 samples.
    ArgumentError
        ``robot`` given but not a robot.
    """
    if robot is not None:
        check_robot(robot)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise IdentificationError(f"cannot read record {os.fspath(path)}: {exc}") from exc
    if not rows:
        raise IdentificationError(f"{os.fspath(path)}: empty record file")
    head = [c.strip() for c in rows[0]]
    n = len(head) - 3
    if n < 1 or head != _header(n):
        raise IdentificationError(f"{os.fspath(path)}: header must be t,u,x_c,phi_1,...,phi_n, "
                                  f"got {','.join(head)!r:.120}")
    if robot is not None and n != robot.n_links:
        raise IdentificationError(f"{os.fspath(path)}: {len(head)} columns (n = {n} links), the robot has "
                                  f"{robot.n_links} links ({robot.n_links + 3} columns expected)")
    body = [r for r in rows[1:] if r]
    for k, r in enumerate(body):
        if len(r) != len(head):
            raise IdentificationError(f"{os.fspath(path)}: row {k + 2} has {len(r)} columns, the header {len(head)}")
    try:
        arr = np.array(body, dtype=float).reshape(len(body), len(head))
    except ValueError as exc:
        raise IdentificationError(f"{os.fspath(path)}: non-numeric value ({exc})") from exc
    rec = Record(t=arr[:, 0].copy(), u=arr[:, 1].copy(), y=arr[:, 2:].copy())
    probe = CartPendulum.from_parameters(Parameters.preset("adjusted")) if robot is None else robot
    if robot is None and n != probe.n_links:
        probe = CartPendulum.from_parameters(Parameters(l=(1.0,) * n, a=(0.5,) * n, m=(1.0,) * n, J=(0.1,) * n,
                                                        d=(0.0,) * n))
    try:
        _check_record(probe, rec.t, rec.y, rec.u)
    except IdentificationError as exc:
        raise IdentificationError(f"{os.fspath(path)}: {exc}") from exc
    return rec
