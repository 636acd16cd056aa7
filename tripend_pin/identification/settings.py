"""Settings of the identification (:class:`IdentificationSettings`): the scale convention, the form, the filters."""

from __future__ import annotations

import dataclasses

import numpy as np

from .._validate import as_count, as_scalar, positive
from ..errors import ArgumentError, IdentificationError, ParameterError
from ..model import CartPendulum, check_robot

__all__ = ["IdentificationSettings"]


@dataclasses.dataclass(frozen=True)
class IdentificationSettings:
    """Settings of :func:`identification` (the scale convention, the equations' form and their filters).

    Attributes
    ----------
    masses : tuple of float or None
        Link masses [kg] (weighed); None takes the robot's.  The link rows cannot see them.
    anchor_link : int
        Link (0-based, negative counts from the top) whose centre-of-mass distance fixes
        the overall scale.
    anchor_com : float or None
        That link's ``a`` [m] (balanced on an edge); None takes the robot's.  Must give the
        link a first moment ``m a + l M_above > 0`` (the top link: ``a > 0``).
    method : {"momentum", "acceleration"}
        ``"momentum"`` (default): Lagrange's equations in momentum form, both sides
        convolved with one smooth kernel (:mod:`~tripend_pin.identification.regressors`);
        unbiased for any kernel, only first derivatives of the angles.  ``"acceleration"``:
        the torque regressor with Savitzky-Golay second derivatives (biased by the filter's
        smoothing; kept for comparison).
    filter_width : float
        Half-width ``T`` [s] of the momentum form's kernel (gain 1/2 at ``0.65 / T`` Hz).
    velocity_window : float
        Savitzky-Golay window [s] of the velocities of the momentum form (degree ``polyorder``).
    window : float
        Savitzky-Golay window [s] of the acceleration form (rounded to an odd number of samples).
    polyorder : int
        Savitzky-Golay polynomial degree, 3 to 5.
    stride : int or None
        Take every ``stride``-th sample into the regression; None: a twentieth of the
        kernel's half-width (momentum) or a thirtieth of the window (acceleration).
    cart_acceleration : {"measured", "input"}
        Cart motion from the measured cart position (same filters as the links), or from
        the applied ``u`` (acceleration form: ``u`` smoothed; momentum form: the cart
        velocity is the integral of ``u`` plus the constant that fits the measured one).
        ``"input"`` needs readings aligned with ``u`` (no measurement delay).
    confidence : float
        Confidence level of the intervals (normal quantile of the standard errors).
    max_condition : float
        Largest condition number of the column-scaled regressor accepted (unexciting data above).
    inertia_floor : float
        Smallest inertia of a link about its centre of mass, relative to ``m l^2`` (the
        consistency constraint ``J >= inertia_floor m l^2`` of the constrained least squares).
    friction : {"auto", "viscous", "coulomb"}
        The joints' friction model: ``"viscous"`` (``d`` per joint), ``"coulomb"`` (``d`` and
        the Coulomb friction ``c`` of :class:`~tripend_pin.parameters.Parameters`, one more
        regressor column per joint: the smoothed sign of its relative velocity), or ``"auto"``
        (default): :func:`~tripend_pin.identification.identify_record` fits both and keeps the
        one with the smaller held-out prediction error; the fits of rows alone
        (:func:`~tripend_pin.identification.base_fit`, ``identification``, ``fit_record``) have
        no held-out data to choose by and fit the viscous model.
    refine : bool
        :func:`~tripend_pin.identification.identify_record` refines the kept model by the
        simulation error (:func:`~tripend_pin.identification.refinement.refine`, clamped-cart records
        with held-out pieces) and keeps the refined model when it predicts the held-out pieces
        better (default True).
    """

    masses: tuple[float, ...] | None = None
    anchor_link: int = -1
    anchor_com: float | None = None
    method: str = "momentum"
    filter_width: float = 0.2
    velocity_window: float = 0.05
    window: float = 0.2
    polyorder: int = 4
    stride: int | None = None
    cart_acceleration: str = "measured"
    confidence: float = 0.95
    max_condition: float = 1e6
    inertia_floor: float = 1e-5
    friction: str = "auto"
    refine: bool = True

    @property
    def coulomb(self) -> bool:
        """The row-level fits estimate the Coulomb friction (``friction == "coulomb"``)."""
        return self.friction == "coulomb"

    def resolve(self, robot: CartPendulum) -> tuple[np.ndarray, int, float]:
        """Check the settings for ``robot`` and resolve its defaults (no record needed: call it before exciting).

        Parameters
        ----------
        robot : CartPendulum
            The nominal robot (link count, lengths, default masses and anchor).

        Returns
        -------
        masses : ndarray, shape (n,)
            Link masses [kg].
        anchor_link : int
            The anchor link, 0-based.
        anchor_com : float
            Its ``a`` [m].

        Raises
        ------
        ArgumentError
            ``robot`` not a robot, an unknown ``method``, ``cart_acceleration`` or ``friction``.
        ParameterError
            Masses not ``n`` positive numbers, an anchor link out of range, ``anchor_com``
            outside ``[0, l]``, a non-positive width, ``confidence`` not in (0, 1), a bad
            ``polyorder`` or ``stride``.
        IdentificationError
            An anchor that fixes no scale: the top link with ``a = 0`` (first moment 0).
        """
        s = self
        check_robot(robot)
        n = robot.n_links
        if s.method not in ("momentum", "acceleration"):
            raise ArgumentError(f"method must be 'momentum' or 'acceleration', got {s.method!r:.40}")
        if s.cart_acceleration not in ("measured", "input"):
            raise ArgumentError(f"cart_acceleration must be 'measured' or 'input', got {s.cart_acceleration!r:.40}")
        if s.friction not in ("auto", "viscous", "coulomb"):
            raise ArgumentError(f"friction must be 'auto', 'viscous' or 'coulomb', got {s.friction!r:.40}")
        try:
            masses = np.asarray(robot.parameters.m if s.masses is None else s.masses, float)
        except (TypeError, ValueError):
            masses = np.array([])
        if masses.shape != (n,) or not np.all(np.isfinite(masses)) or np.any(masses <= 0):
            raise ParameterError(f"masses must be {n} positive numbers, got {s.masses!r:.80}")
        if isinstance(s.anchor_link, bool) or not isinstance(s.anchor_link, (int, np.integer)) \
                or not -n <= s.anchor_link < n:
            raise ParameterError(f"anchor_link must be an integer in [-{n}, {n - 1}], got {s.anchor_link!r}")
        k = int(s.anchor_link) % n
        l_k = robot.parameters.l[k]
        a_k = robot.parameters.a[k] if s.anchor_com is None else as_scalar("anchor_com", s.anchor_com)
        if not 0.0 <= a_k <= l_k:
            raise ParameterError(f"anchor_com must lie in [0, l] = [0, {l_k}], got {a_k}")
        if k == n - 1 and not a_k > 0.0:
            raise IdentificationError(f"the anchor (top link {n}) has a = {a_k:g} m: its first moment m a is then 0 "
                                      f"and fixes no scale (every identified value would be 0); give the top link's "
                                      f"a > 0 (anchor_com) or anchor a lower link (anchor_link)")
        for name in ("filter_width", "velocity_window", "window", "confidence", "max_condition", "inertia_floor"):
            positive(name, getattr(s, name))
        if not s.confidence < 1.0:
            raise ParameterError(f"confidence must be < 1, got {s.confidence}")
        if as_count("polyorder", s.polyorder, 3) > 5:
            raise ParameterError(f"polyorder must be 3, 4 or 5, got {s.polyorder}")
        if s.stride is not None:
            as_count("stride", s.stride, 1)
        return masses, k, a_k
