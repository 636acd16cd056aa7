"""Least-squares identification of the link parameters from a record (:func:`identification`, :func:`identify`).

The method and the scale convention are described in :mod:`tripend_pin.identification`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.signal import savgol_filter
from scipy.stats import norm

from .._validate import as_count, positive
from ..errors import ArgumentError, IdentificationError, ParameterError
from ..model import CartPendulum, check_robot
from ..parameters import Parameters
from .records import check_record

__all__ = ["IdentificationSettings", "Identification", "identification", "identify"]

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
    t, y, u = check_record(robot, t, y, u)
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
