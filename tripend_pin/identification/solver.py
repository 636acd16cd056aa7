"""Least-squares identification of the link parameters from a record (:func:`identification`, :func:`identify`).

The method and the scale convention are described in :mod:`tripend_pin.identification`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy.stats import chi2, norm

from .._validate import positive
from ..errors import ArgumentError, IdentificationError, ParameterError
from ..model import CartPendulum, check_robot
from ..parameters import Parameters
from ..records import Record
from .consistency import consistent_least_squares
from .records import check_record
from .rows import filtered_rows
from .settings import IdentificationSettings

__all__ = ["Identification", "BaseFit", "base_fit", "fit_record", "identification", "identify"]

@dataclasses.dataclass(frozen=True)
class Identification:
    """Result of :func:`identification`.

    Attributes
    ----------
    parameters : Parameters
        The identified set: ``l``, the cart values, ``g`` and limits from the robot, ``m``
        and the anchor's ``a`` as given, the other ``a``, all ``J`` and ``d`` (and ``c`` with
        the Coulomb model; 0 with the viscous one) identified.
    intervals : dict of str to ndarray, shape (n,)
        Half-widths of the ``confidence`` intervals of ``a``, ``J``, ``d`` (and ``c`` with the
        Coulomb model) (0 for given values).
    std : dict of str to ndarray, shape (n,)
        Standard errors of ``a``, ``J``, ``d`` (and ``c``) (0 for given values).
    base : ndarray, shape (3 n,) or (4 n,)
        Base parameters ``[h_1..h_n, I_1..I_n, d_1..d_n]`` (module docstring), then ``c_1..c_n``
        with the Coulomb model.
    base_std : ndarray, shape (3 n,) or (4 n,)
        Their standard errors (0 for the anchor).
    residual : float
        RMS of the link-row residuals relative to the RMS of the link-row torque terms.
    condition : float
        Condition number of the column-scaled regressor.
    samples : int
        Samples used in the regression.
    adjusted : tuple of str
        Parameters held on a bound by the consistency constraints (e.g. ``"d[3]"``, ``"J[1]"``).
    active : tuple of str
        The active constraints of the constrained least squares (e.g. ``"J[1] >= 4.5e-08"``,
        ``"a[2] <= l"``, ``"d[3] >= 0"``; :mod:`~tripend_pin.identification.consistency`).
    distance : float
        Mahalanobis distance of the consistent set from the unconstrained estimate (0 when no
        constraint is active); beyond the ``confidence`` region the fit is refused.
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
    active: tuple[str, ...] = ()
    distance: float = 0.0

    def table(self) -> str:
        """A plain-text table of the identified link parameters with their intervals.

        Returns
        -------
        str
        """
        p = self.parameters
        coulomb = "c" in self.intervals
        lines = [f"{'link':>4} {'m [kg]':>9} {'a [m]':>18} {'J [kg m^2]':>22} {'d [N m s/rad]':>22}"
                 + (f" {'c [N m]':>22}" if coulomb else "")]
        for i in range(p.n_links):
            iv = {k: v[i] for k, v in self.intervals.items()}
            lines.append(f"{i + 1:>4} {p.m[i]:9.4f} {p.a[i]:9.4f} +-{iv['a']:<6.4f} "
                         f"{p.J[i]:11.5f} +-{iv['J']:<7.5f} {p.d[i]:11.5f} +-{iv['d']:<7.5f}"
                         + (f" {p.c[i]:11.5f} +-{iv['c']:<7.5f}" if coulomb else ""))
        lines.append(f"residual {self.residual:.2e}, condition {self.condition:.3g}, {self.samples} samples")
        if self.active:
            lines.append(f"active constraints: {', '.join(self.active)} ({self.distance:.2f} standard errors "
                         f"from the unconstrained estimate)")
        return "\n".join(lines)


def _uniform(t: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The record on a uniform grid (linear interpolation when the sampling jitters) and its interval."""
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.abs(dt - h).max() <= 1e-6 * h + 1e-12:
        return t, cols, float(t[-1] - t[0]) / (len(t) - 1)  # the mean step: exact for a shifted time axis
    grid = t[0] + h * np.arange(int(math.floor((t[-1] - t[0]) / h + 1e-9)) + 1)
    return grid, np.column_stack([np.interp(grid, t, c) for c in cols.T]), h


@dataclasses.dataclass(frozen=True)
class BaseFit:
    """What a record determines: the base parameters up to one common factor (:func:`base_fit`).

    The link rows are homogeneous in the base parameters, so the least-squares solution
    scales exactly with the anchor's first moment; ``shape`` is the solution for a first
    moment of 1 and :meth:`physical` applies a convention (masses and the anchor's ``a``).

    Raises
    ------
    ArgumentError
        ``robot`` not a robot, ``settings`` not an IdentificationSettings.

    Attributes
    ----------
    robot : CartPendulum
        The nominal robot of the fit (lengths, coordinates, defaults).
    settings : IdentificationSettings
        The settings of the fit (anchor link, confidence).
    shape : ndarray, shape (3 n,) or (4 n,)
        ``[h, I, d]`` (then ``c`` with ``settings.friction == "coulomb"``) for an anchor first
        moment ``h_anchor = 1``.
    shape_cov : ndarray, shape (3 n, 3 n) or (4 n, 4 n)
        Its covariance (zero row and column for the anchor).
    residual : float
        RMS of the link-row residuals relative to the RMS of the link-row terms.
    condition : float
        Condition number of the column-scaled regressor.
    samples : int
        Samples used in the regression.
    information : ndarray, shape (3 n, 3 n) or (4 n, 4 n), or None
        The weighted normal matrix ``A^T A`` of the least squares for ``shape`` (zero anchor row
        and column): the metric of the constrained fit.  None: the inverse of ``shape_cov``.
    """

    robot: CartPendulum
    settings: IdentificationSettings
    shape: np.ndarray
    shape_cov: np.ndarray
    residual: float
    condition: float
    samples: int
    information: np.ndarray | None = None

    def __post_init__(self) -> None:
        check_robot(self.robot)
        if not isinstance(self.settings, IdentificationSettings):
            raise ArgumentError(f"settings must be an IdentificationSettings, got {type(self.settings).__name__}")

    def physical(self, masses: Any = None, anchor_com: float | None = None) -> Identification:
        """The physical parameters under a convention: given masses and the anchor's ``a``.

        Parameters
        ----------
        masses : array_like, shape (n,), optional
            Link masses [kg]; default the settings' (or the robot's).
        anchor_com : float, optional
            The anchor link's ``a`` [m]; default the settings' (or the robot's).

        Returns
        -------
        Identification

        Raises
        ------
        ParameterError, IdentificationError
            As :meth:`IdentificationSettings.resolve`; estimates that are not physically
            consistent under this convention.
        """
        s, (m, anchor, a_anchor) = self._convention(masses, anchor_com)
        h_anchor = _first_moments(self.robot, m, anchor, a_anchor)
        stats = dict(residual=self.residual, condition=self.condition, samples=self.samples)
        info = self.information if self.information is not None else np.linalg.pinv(self.shape_cov)
        return _physical(self.robot, self.shape * h_anchor, self.shape_cov * h_anchor**2, info / h_anchor**2, m,
                         anchor, a_anchor, s, stats)

    def _convention(self, masses: Any,
                    anchor_com: float | None) -> tuple[IdentificationSettings, tuple[np.ndarray, int, float]]:
        """The settings with the given masses and anchor centre of mass, and their resolved convention."""
        s = self.settings
        if masses is not None:
            s = dataclasses.replace(s, masses=tuple(np.asarray(masses, float).ravel()))
        if anchor_com is not None:
            s = dataclasses.replace(s, anchor_com=anchor_com)
        return s, s.resolve(self.robot)

    def nearest_consistent(self, masses: Any = None, anchor_com: float | None = None, *,
                           margin: float = 0.02) -> Identification:
        """The physically consistent convention nearest to the given masses and anchor (masses not weighed).

        Minimises ``sum log(m_j / m0_j)^2 + log(a / a0)^2`` over the masses and the anchor's
        ``a`` such that every ``a_j`` lies in ``[margin l_j, (1 - margin) l_j]`` and every
        ``J_j >= margin`` times the robot's ``J_j`` (SLSQP).  The link
        accelerations do not depend on the choice (module docstring of
        :mod:`tripend_pin.identification`), so this is for a rig whose masses are guesses.

        Parameters
        ----------
        masses : array_like, shape (n,), optional
            The guessed masses [kg] (default the settings' or the robot's).
        anchor_com : float, optional
            The guessed anchor ``a`` [m] (default the settings' or the robot's).
        margin : float
            Relative distance kept from the bounds (0 < margin < 0.5).

        Returns
        -------
        Identification
            With ``parameters.m`` and the anchor's ``a`` the ones found.

        Raises
        ------
        ParameterError
            A bad guess or margin.
        IdentificationError
            No consistent convention found: the message names the link and the bound that no
            masses and anchor satisfy.
        """
        s, (m0, anchor, a0) = self._convention(masses, anchor_com)
        margin = positive("margin", margin)
        if not margin < 0.5:
            raise ParameterError(f"margin must be < 0.5, got {margin}")
        robot, n = self.robot, self.robot.n_links
        l = np.asarray(robot.parameters.l)
        a0 = min(max(a0, 2 * margin * l[anchor]), (1 - 2 * margin) * l[anchor])
        shape = self.shape

        def split(z: np.ndarray) -> tuple[np.ndarray, float]:
            return m0 * np.exp(z[:n]), a0 * math.exp(z[n])

        def physical(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            m, a_k = split(z)
            return _link_values(shape * _first_moments(robot, m, anchor, a_k), m, l, anchor, a_k)

        J_ref = np.asarray(robot.parameters.J, float)

        def constraints(z: np.ndarray) -> np.ndarray:
            a, J = physical(z)
            return np.concatenate([a / l - margin, 1 - margin - a / l, J / J_ref - margin])

        from scipy.optimize import minimize

        res = minimize(lambda z: float(z @ z), np.zeros(n + 1), jac=lambda z: 2 * z, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": constraints}], options={"maxiter": 200})
        g = constraints(res.x)
        if np.min(g) < -1e-6 or not np.all(np.isfinite(res.x)):
            k = int(np.argmin(g))
            j, kind = k % n, ("a >= margin l", "a <= (1 - margin) l", "J >= margin J_robot")[k // n]
            a, J = physical(res.x)
            m, a_k = split(res.x)
            raise IdentificationError(
                f"physically impossible estimate: no masses and anchor make every link consistent; nearest found "
                f"(masses {', '.join(f'{v:.4g}' for v in m)} kg, anchor a = {a_k:.4g} m) still has link {j + 1} "
                f"with a = {a[j]:.4g} m, J = {J[j]:.4g} kg m^2 against {kind} (margin {margin:g}); the record's "
                f"ratios of first moments and inertias admit no consistent link {j + 1}: check the lengths and the "
                f"record")
        m, a_k = split(res.x)
        return self.physical(m, a_k)


def _first_moments(robot: CartPendulum, masses: np.ndarray, anchor: int, a_anchor: float) -> float:
    """The anchor link's first moment ``m a + l M_above`` [kg m]."""
    M_above = float(np.sum(masses[anchor + 1:]))
    return float(masses[anchor] * a_anchor + robot.parameters.l[anchor] * M_above)


def base_fit(robot: CartPendulum, t: Any, y: Any, u: Any, settings: IdentificationSettings | None = None) -> BaseFit:
    """Least squares of the record's base parameters up to scale (the first half of :func:`identification`).

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot (lengths, joint coordinates of ``y``).
    t : array_like, shape (N,)
        Sample times [s], strictly increasing (resampled when not uniform).
    y : array_like, shape (N, nq)
        Measured ``[x_c, phi_1..phi_n]`` [m, rad] (relative joint angles; unwrapped here).
    u : array_like, shape (N,)
        Applied cart acceleration [m/s^2].
    settings : IdentificationSettings, optional
        Form and filters; the convention is checked here and applied by :meth:`BaseFit.physical`.

    Returns
    -------
    BaseFit

    Raises
    ------
    ArgumentError, ParameterError, IdentificationError
        As :func:`identification`, except the physical consistency (checked by :meth:`BaseFit.physical`).
    """
    s = _checked_settings(robot, settings)
    t, y, u = check_record(robot, t, y, u)
    return _fit(robot, s, [_piece_rows(robot, t, y, u, s)])


def fit_record(robot: CartPendulum, record: Record, settings: IdentificationSettings | None = None) -> BaseFit:
    """:func:`base_fit` of a record's pieces that are not held out, each filtered on its own.

    Each piece is resampled, differentiated and filtered alone and loses its ends (the
    filters' half-widths); the rows of all pieces enter one least squares, their errors
    correlated within a piece only.  A clamped cart (``record.clamped``) gives the link rows
    with no cart motion, so no input is needed.

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot (lengths, link count).
    record : tripend_pin.records.Record
        The record (absolute angles, :func:`tripend_pin.records.read_record`).
    settings : IdentificationSettings, optional

    Returns
    -------
    BaseFit

    Raises
    ------
    ArgumentError, ParameterError
        As :func:`base_fit`; ``record`` not a Record.
    IdentificationError
        As :func:`base_fit`, naming the piece; a record for another link count;
        ``cart_acceleration="input"`` on a record without input.
    """
    s = _checked_settings(robot, settings)
    if not isinstance(record, Record):
        raise ArgumentError(f"record must be a tripend_pin.records.Record, got {type(record).__name__}")
    if record.n_links != robot.n_links:
        raise IdentificationError(f"the record has {record.n_links} links, the robot {robot.n_links}")
    segments = []
    for piece in record.fit_pieces:
        y = (piece.q - robot.maps.phi) @ robot.maps.Tinv.T  # the robot's joint coordinates
        if piece.u is None and s.cart_acceleration == "input" and not record.clamped:
            raise IdentificationError(f"piece {piece.name}: no input recorded; use cart_acceleration='measured'")
        u = np.zeros(piece.samples) if piece.u is None else piece.u
        try:
            segments.append(_piece_rows(robot, *check_record(robot, piece.t, y, u), s))
        except IdentificationError as exc:
            raise IdentificationError(f"piece {piece.name}: {exc}") from exc
    return _fit(robot, s, segments)


def _checked_settings(robot: CartPendulum, settings: IdentificationSettings | None) -> IdentificationSettings:
    check_robot(robot)
    s = IdentificationSettings() if settings is None else settings
    if not isinstance(s, IdentificationSettings):
        raise ArgumentError(f"settings must be an IdentificationSettings, got {type(s).__name__}")
    s.resolve(robot)
    return s


def _piece_rows(robot: CartPendulum, t: np.ndarray, y: np.ndarray, u: np.ndarray,
                s: IdentificationSettings) -> tuple[np.ndarray, int]:
    """The filtered link rows ``(R, n, 3 n or 4 n)`` of one contiguous piece and the rows its errors correlate over."""
    t, cols, h = _uniform(t, np.column_stack([y, u]))
    nq, prm = robot.nq, robot.parameters
    # the record in the generated model's joint coordinates (through the absolute angles)
    gen = CartPendulum.from_parameters(prm)
    yr = cols[:, :nq].copy()
    yr[:, 1:] = np.unwrap(yr[:, 1:], axis=0)
    q_abs = yr @ robot.maps.T.T + robot.maps.phi
    qr = (q_abs - gen.maps.phi) @ gen.maps.Tinv.T
    Phi, _, correlated = filtered_rows(gen, qr, cols[:, nq], h, s)
    return Phi, correlated


def _fit(robot: CartPendulum, s: IdentificationSettings, segments: list[tuple[np.ndarray, int]]) -> BaseFit:
    """Weighted least squares of the base parameters for an anchor first moment of 1 over the pieces' rows."""
    n = robot.n_links
    _, anchor, _ = s.resolve(robot)
    Phi = np.concatenate([p for p, _ in segments])
    cols = Phi.shape[2]  # 3 n, or 4 n with the Coulomb friction
    sizes = [len(p) for p, _ in segments]
    correlated = max(c for _, c in segments)
    free = [c for c in range(cols) if c != anchor]
    A_all = Phi.reshape(-1, cols)
    rhs = -A_all[:, anchor]  # the anchor's first moment set to 1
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
    w = np.tile(1.0 / sigma, len(Phi))
    Aw, bw = A * w[:, None], rhs * w
    theta = np.linalg.lstsq(Aw / col, bw, rcond=None)[0] / col
    r = Aw @ theta - bw
    cov_full, info_full = np.zeros((cols, cols)), np.zeros((cols, cols))
    cov_full[np.ix_(free, free)] = _long_run_covariance(Aw, r, n, correlated, sizes)
    info_full[np.ix_(free, free)] = Aw.T @ Aw
    torque_scale = math.sqrt(float(np.mean(rhs**2)) + float(np.mean((A * theta) ** 2)))
    residual = float(np.sqrt(np.mean((A @ theta - rhs) ** 2)) / torque_scale)
    return BaseFit(robot, s, np.insert(theta, anchor, 1.0), cov_full, residual, cond, len(Phi), info_full)


def identification(robot: CartPendulum, t: Any, y: Any, u: Any,
                   settings: IdentificationSettings | None = None) -> Identification:
    """Identify the link parameters from a measured record (the full result; :func:`identify` returns the set).

    :func:`base_fit` then :meth:`BaseFit.physical` under the settings' convention.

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
        Scale convention, form and filters (defaults: :class:`IdentificationSettings`).

    Returns
    -------
    Identification

    Raises
    ------
    ArgumentError
        ``robot`` is not a robot, or a wrong kind of setting.
    ParameterError
        A bad setting (masses, anchor link or value, widths).
    IdentificationError
        An anchor that fixes no scale (the top link's ``a = 0``), a wrong column count,
        NaN or inf, non-monotone time, a record too short for the filters, a rank-deficient
        regressor (unexciting data), or estimates that are not physically consistent
        (``a`` outside ``[0, l]``, ``J <= 0`` or ``d < 0`` beyond their intervals).
    """
    return base_fit(robot, t, y, u, settings).physical()


def _long_run_covariance(Aw: np.ndarray, r: np.ndarray, n: int, lags: int, sizes: list[int]) -> np.ndarray:
    """Newey-West covariance of the least-squares estimate with residuals correlated over ``lags`` samples.

    ``(A^T A)^-1 Omega (A^T A)^-1``, ``Omega`` the Bartlett-weighted sum of the lagged products of
    the per-sample scores ``sum_links a_i r_i`` within each piece (``sizes`` samples each; the
    filtered rows' errors are correlated over the filter's support, with negative lobes that a
    plain inflation factor cannot represent, and not across pieces).
    """
    S_all = (Aw * r[:, None]).reshape(-1, n, Aw.shape[1]).sum(axis=1)
    omega = np.zeros((Aw.shape[1], Aw.shape[1]))
    for S in np.split(S_all, np.cumsum(sizes)[:-1]):
        omega += S.T @ S
        for k in range(1, min(lags, len(S) - 1) + 1):
            g = S[k:].T @ S[:-k]
            omega += (1.0 - k / (lags + 1.0)) * (g + g.T)
    H = np.linalg.inv(Aw.T @ Aw)
    return H @ omega @ H * (len(r) / max(len(r) - Aw.shape[1], 1))


def _link_values(base: np.ndarray, masses: np.ndarray, l: np.ndarray, anchor: int,
                 a_anchor: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres of mass ``a`` and inertias ``J`` of the links from the base parameters ``(h, I, ...)`` and the masses.

    ``h_j = m_j a_j + l_j M_j``, ``I_j = J_j + m_j a_j^2 + l_j^2 M_j`` with ``M_j`` the mass above
    link ``j``; the anchor link's centre of mass is the convention ``a_anchor``.
    """
    n = masses.size
    M_up = np.concatenate([np.cumsum(masses[::-1])[::-1][1:], [0.0]])
    a = (base[:n] - l * M_up) / masses
    a[anchor] = a_anchor
    return a, base[n:2 * n] - l * l * M_up - masses * a * a


def _violations(a: np.ndarray, J: np.ndarray, friction: np.ndarray, l: np.ndarray, half: np.ndarray) -> list[str]:
    """The unconstrained estimate's inconsistencies, as the user reads them (``friction`` = ``[d, c]`` or ``d``)."""
    n, out = a.size, []
    d, c = friction[:n], friction[n:]
    for j in range(n):
        if not 0.0 <= a[j] <= l[j]:
            out.append(f"centre of mass of link {j + 1} a = {a[j]:.4g} m outside [0, l = {l[j]:.4g}] (+-{half[j]:.2g})")
        if J[j] <= 0:
            out.append(f"inertia of link {j + 1} J = {J[j]:.4g} kg m^2 <= 0 (+-{half[n + j]:.2g})")
        if d[j] < 0:
            out.append(f"friction of link {j + 1} d = {d[j]:.4g} N m s/rad < 0 (+-{half[2 * n + j]:.2g})")
        if c.size and c[j] < 0:
            out.append(f"Coulomb friction of link {j + 1} c = {c[j]:.4g} N m < 0 (+-{half[3 * n + j]:.2g})")
    return out


def _std_of(base: np.ndarray, cov: np.ndarray, masses: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Standard errors of ``(a, J, d[, c])``: the covariance of the base parameters through the linearised map."""
    n = masses.size
    G = np.eye(len(base))  # the friction entries are base parameters themselves
    for j in range(n):
        G[j, j] = 1.0 / masses[j]
        G[n + j, j] = -2.0 * a[j]
    return np.sqrt(np.maximum(np.diag(G @ cov @ G.T), 0.0))


def _physical(robot: CartPendulum, base: np.ndarray, cov: np.ndarray, info: np.ndarray, masses: np.ndarray,
              anchor: int, a_anchor: float, s: IdentificationSettings, stats: dict[str, Any]) -> Identification:
    """Masses, centres of mass, inertias and friction from the base parameters: the consistent least squares."""
    prm = robot.parameters
    n = robot.n_links
    l = np.asarray(prm.l)
    z = float(norm.ppf(0.5 + s.confidence / 2))
    floor = s.inertia_floor * masses * l * l
    a_u, J_u = _link_values(base, masses, l, anchor, a_anchor)
    fit = consistent_least_squares(base, info, cov, masses, l, anchor, floor)
    if fit.active:
        limit = math.sqrt(float(chi2.ppf(s.confidence, 3 * n - 1)))
        if not fit.distance <= limit:
            why = "; ".join(_violations(a_u, J_u, base[2 * n:], l, z * _std_of(base, cov, masses, a_u)))
            raise IdentificationError(
                f"physically impossible estimate: {why}; the nearest consistent set ({', '.join(fit.active)}) lies "
                f"{fit.distance:.3g} standard errors from the estimate, beyond its {s.confidence:.0%} region "
                f"({limit:.3g}); check masses, anchor and the record")
    base = fit.base
    a, J = _link_values(base, masses, l, anchor, a_anchor)
    a, J, f = np.clip(a, 0.0, l), np.maximum(J, floor), np.maximum(base[2 * n:], 0.0)  # rounding at active bounds
    d, c = f[:n], (f[n:] if f.size > n else np.zeros(n))  # the viscous model has no Coulomb friction
    std = _std_of(base, cov, masses, a)
    adjusted = tuple(con.split(" ")[0] for con in fit.active)
    try:
        params = prm.replace(m=tuple(masses), a=tuple(a), J=tuple(J), d=tuple(d), c=tuple(c), name="identified")
    except ParameterError as exc:
        raise IdentificationError(f"physically impossible estimate: {exc}") from exc
    zero_a = np.arange(n) == anchor
    std_a = np.where(zero_a, 0.0, std[:n])
    stds = {"a": std_a, "J": std[n:2 * n], "d": std[2 * n:3 * n]}
    if f.size > n:
        stds["c"] = std[3 * n:]
    base_std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return Identification(parameters=params, intervals={k: z * v for k, v in stds.items()}, std=stds, base=base,
                          base_std=base_std, adjusted=adjusted, active=fit.active, distance=fit.distance, **stats)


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
