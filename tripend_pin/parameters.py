"""Physical parameters of an n-link pendulum on a cart.

The notation follows the report (chapter 1): for link ``i`` (1-based in the
report, 0-based in the tuples here) ``l`` is the joint-to-joint length, ``a``
the joint-to-centre-of-mass distance (``r_i`` in the report), ``m`` the mass,
``J`` the moment of inertia about the centre of mass (axis parallel to the
joint axis) and ``d`` the viscous friction coefficient on the *relative* joint
velocity (eq. 1.5).  The cart has mass ``m0`` and viscous friction ``d0``.

Coulomb friction
----------------
A real bearing also has a velocity-independent (Coulomb) friction: ``c`` per link
joint and ``c0`` for the cart, acting on the same relative joint velocities ``v``
as ``d``, as the smoothed sign ``tau_c = -c tanh(v / v_eps)`` with the fixed
smoothing velocity ``v_eps =`` :data:`COULOMB_SMOOTHING` ``= 0.01`` rad/s (m/s for
the cart).  The choice: a free swing reverses a joint at some 10 rad/s^2, so
``|v| < v_eps`` lasts about 1 ms, one sample of a 1 kHz record: the term is a sign
everywhere else; and the slope ``c / v_eps`` it puts into the dynamics (the largest
rate ``c / (v_eps J)``, 10-100 1/s for ``c`` = 0.002-0.02 N m on these links) keeps the ODE non-stiff
for the explicit integrators and the linearisations smooth.  Both default to 0:
a model without Coulomb friction is exactly the viscous one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = ["Parameters", "PRESETS", "COULOMB_SMOOTHING"]

#: Smoothing velocity ``v_eps`` of the Coulomb friction ``-c tanh(v / v_eps)`` [rad/s, m/s for the cart]
#: (module docstring: why this value).
COULOMB_SMOOTHING = 0.01

# Cart values are not identified by the report's reference rig (it is driven by a
# cart velocity controller, so the cart acceleration is the input); they only enter
# the cart force of eq. 1.6.  See docs/conventions.md, "Cart mass and friction".
_CART = {"m0": 1.0, "d0": 0.5}

PRESETS: dict[str, dict[str, tuple[float, ...]]] = {
    "adjusted": {
        "l": (0.319, 0.419, 0.480),
        "a": (0.221, 0.225, 0.185),
        "m": (0.653, 0.852, 0.615),
        "J": (0.009, 0.024, 0.021),
        "d": (0.016, 0.005, 0.001),
    },
    "experimental": {
        "l": (0.323, 0.418, 0.480),
        "a": (0.209, 0.270, 0.224),
        "m": (0.870, 0.928, 0.552),
        "J": (0.013, 0.024, 0.019),
        "d": (0.015, 0.015, 0.015),
    },
}

_LINK_FIELDS = ("l", "a", "m", "J", "d", "c")
_REQUIRED = ("l", "a", "m", "J", "d")
_SCALARS = ("m0", "d0", "g", "x_max", "v_max", "u_max", "f_max", "c0")


@dataclass(frozen=True)
class Parameters:
    """Physical parameters and limits of a pendulum with ``n`` links on a cart.

    Parameters
    ----------
    l, a, m, J, d : tuple of float, length n
        Per link: length [m], joint-to-CoM distance [m], mass [kg], inertia
        about the CoM [kg m^2], viscous friction on the relative joint velocity
        [N m s/rad].
    m0 : float
        Cart mass [kg] (everything rigidly attached to the cart).
    d0 : float
        Cart viscous friction [N s/m].
    g : float
        Gravitational acceleration [m/s^2], acting along -z of the world.
    x_max : float
        Half-length of the cart track [m]: the cart must stay in [-x_max, x_max].
    v_max : float
        Cart speed limit [m/s].
    u_max : float
        Cart acceleration limit [m/s^2] (the input of the partially linearised model).
    f_max : float
        Cart force limit [N].
    c : tuple of float, length n, optional
        Coulomb friction of each link joint [N m] (on the relative joint velocity,
        smoothed: module docstring); zeros by default.
    c0 : float, optional
        Cart Coulomb friction [N]; 0 by default.
    name : str, optional
        Label of the set (a preset's name, ``"custom"`` by default); ignored by ``==``.

    Raises
    ------
    ParameterError
        If any value is non-physical: non-positive mass, length or inertia, a CoM
        outside its link (``a`` not in [0, l]), negative damping or Coulomb friction, tuples of
        different lengths, non-finite values or non-positive limits.

    Examples
    --------
    >>> p = Parameters.preset("adjusted")
    >>> p.n_links
    3
    >>> p.replace(m=(0.7, 0.852, 0.615)).m[0]
    0.7
    """

    l: tuple[float, ...]
    a: tuple[float, ...]
    m: tuple[float, ...]
    J: tuple[float, ...]
    d: tuple[float, ...]
    m0: float = _CART["m0"]
    d0: float = _CART["d0"]
    g: float = 9.81
    x_max: float = 1.0
    v_max: float = 5.0
    u_max: float = 80.0
    f_max: float = 400.0
    c: tuple[float, ...] = ()
    c0: float = 0.0
    name: str = field(default="custom", compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ParameterError(f"parameter set name must be a string, got {self.name!r:.60}")
        lengths = set()
        if isinstance(self.c, tuple) and not self.c:  # the default: no Coulomb friction on any joint
            object.__setattr__(self, "c", (0.0,) * len(np.atleast_1d(np.asarray(self.l, dtype=object))))
        for key in _LINK_FIELDS:
            value = getattr(self, key)
            try:
                tup = tuple(float(v) for v in np.atleast_1d(np.asarray(value, dtype=float)))
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"parameter {key!r} must be a sequence of numbers, got {value!r}") from exc
            object.__setattr__(self, key, tup)
            lengths.add(len(tup))
        if len(lengths) != 1:
            sizes = {k: len(getattr(self, k)) for k in _LINK_FIELDS}
            raise ParameterError(f"per-link parameters must all have the same length, got {sizes}")
        if self.n_links < 1:
            raise ParameterError("at least one link is required (n_links >= 1)")
        for key in _SCALARS:
            try:
                object.__setattr__(self, key, float(getattr(self, key)))
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"parameter {key!r} must be a number, got {getattr(self, key)!r}") from exc
        self._check()

    def _check(self) -> None:
        for key in (*_LINK_FIELDS, *_SCALARS):
            if not np.all(np.isfinite(getattr(self, key))):
                raise ParameterError(f"parameter {key!r} must be finite, got {getattr(self, key)}")
        for i in range(self.n_links):
            link = f"link {i + 1}"
            if self.m[i] <= 0:
                raise ParameterError(f"mass m of {link} must be > 0, got {self.m[i]}")
            if self.l[i] <= 0:
                raise ParameterError(f"length l of {link} must be > 0, got {self.l[i]}")
            if not 0.0 <= self.a[i] <= self.l[i]:
                raise ParameterError(
                    f"centre of mass of {link} must lie inside the link (0 <= a <= l = {self.l[i]}), "
                    f"got a = {self.a[i]}"
                )
            if self.J[i] <= 0:
                raise ParameterError(f"inertia J of {link} must be > 0, got {self.J[i]}")
            if self.d[i] < 0:
                raise ParameterError(f"damping d of {link} must be >= 0, got {self.d[i]}")
            if self.c[i] < 0:
                raise ParameterError(f"Coulomb friction c of {link} must be >= 0, got {self.c[i]}")
        if self.m0 <= 0:
            raise ParameterError(f"cart mass m0 must be > 0, got {self.m0}")
        if self.d0 < 0:
            raise ParameterError(f"cart damping d0 must be >= 0, got {self.d0}")
        if self.c0 < 0:
            raise ParameterError(f"cart Coulomb friction c0 must be >= 0, got {self.c0}")
        if self.g < 0:
            raise ParameterError(f"gravity g must be >= 0, got {self.g}")
        for key in ("x_max", "v_max", "u_max", "f_max"):
            if getattr(self, key) <= 0:
                raise ParameterError(f"limit {key} must be > 0, got {getattr(self, key)}")

    @property
    def n_links(self) -> int:
        """Number of pendulum links ``n``."""
        return len(self.l)

    @classmethod
    def preset(cls, name: str = "adjusted") -> Parameters:
        """Return a named parameter set.

        Parameters
        ----------
        name : {"adjusted", "experimental"}
            ``"adjusted"`` is the identified set the report's numbers come from
            (the package default); ``"experimental"`` is the set measured on the rig.

        Returns
        -------
        Parameters
            The preset, named ``name``.

        Raises
        ------
        ParameterError
            Unknown preset name.
        """
        if name not in PRESETS:
            raise ParameterError(f"unknown parameter preset {name!r}; choose one of {sorted(PRESETS)}")
        p = PRESETS[name]
        return cls(l=p["l"], a=p["a"], m=p["m"], J=p["J"], d=p["d"], name=name)

    def replace(self, **changes: Any) -> Parameters:
        """Return a copy with some fields changed (validated like a new instance).

        Parameters
        ----------
        **changes : object
            New values of fields (``l, a, m, J, d, m0, d0, g, x_max, v_max, u_max,
            f_max, c, c0, name``); ``name`` becomes ``"custom"`` unless given.

        Returns
        -------
        Parameters

        Raises
        ------
        ParameterError
            An unknown field name, or a new value that is non-physical.
        """
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {sorted(unknown)}; valid names are {[f.name for f in dataclasses.fields(self)]}"
            )
        if "name" not in changes:
            changes["name"] = "custom"
        if "c" not in changes and not any(self.c):
            changes["c"] = ()  # no Coulomb friction stays none, whatever the new number of links
        return dataclasses.replace(self, **changes)

    def scaled(self, *, mass: float = 1.0, length: float = 1.0) -> Parameters:
        """Return the parameters with all link masses and lengths scaled uniformly.

        Inertias scale as ``mass * length**2`` so that the links stay geometrically
        similar; ``a`` scales with ``length``.  Cart values are unchanged.

        Parameters
        ----------
        mass : float, optional
            Factor of the link masses (and of the inertias).
        length : float, optional
            Factor of ``l`` and ``a`` (inertias scale with its square).

        Returns
        -------
        Parameters
            The scaled set (named ``"custom"``).

        Raises
        ------
        ParameterError
            A factor that makes a value non-physical (e.g. ``mass <= 0``).
        """
        return self.replace(
            l=tuple(v * length for v in self.l),
            a=tuple(v * length for v in self.a),
            m=tuple(v * mass for v in self.m),
            J=tuple(v * mass * length**2 for v in self.J),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dictionary (JSON serialisable) of all fields."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Parameters:
        """Inverse of :meth:`to_dict` (validated).

        Parameters
        ----------
        data : dict
            Field names to values; the per-link fields ``l, a, m, J, d`` are
            required, the others take their defaults.

        Returns
        -------
        Parameters

        Raises
        ------
        ParameterError
            ``data`` is not a dict, has unknown or missing keys, or non-physical values.
        """
        if not isinstance(data, dict):
            raise ParameterError(f"a parameter dictionary is required, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ParameterError(f"unknown parameter(s) {sorted(map(str, unknown))} in parameter dictionary")
        missing = [k for k in _REQUIRED if k not in data]
        if missing:
            raise ParameterError(f"parameter dictionary lacks the per-link field(s) {missing}")
        return cls(**data)

    def allclose(self, other: Parameters, rtol: float = 1e-12, atol: float = 1e-15) -> bool:
        """True when every physical field of ``other`` equals this one to tolerance.

        Compares the link and cart values, ``g`` and the limits (not ``name``) with
        :func:`numpy.allclose`; sets with different numbers of links are not close.

        Parameters
        ----------
        other : Parameters
            The set to compare with.
        rtol, atol : float, optional
            Relative and absolute tolerances of :func:`numpy.allclose`.

        Returns
        -------
        bool
        """
        if self.n_links != other.n_links:
            return False
        keys = (*_LINK_FIELDS, *_SCALARS)
        return all(np.allclose(getattr(self, k), getattr(other, k), rtol=rtol, atol=atol) for k in keys)
