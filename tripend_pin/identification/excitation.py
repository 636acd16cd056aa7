"""The identification excitation: a safe multisine from hanging rest to hanging rest (:func:`excitation`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._validate import as_count, positive
from ..errors import ArgumentError, ParameterError
from ..model import CartPendulum, check_robot
from ..simulate import SimulationResult, simulate

__all__ = ["ExcitationSettings", "Excitation", "excitation"]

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
