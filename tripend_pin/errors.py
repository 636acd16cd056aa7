"""Exception hierarchy of tripend-pin.

Every error raised on purpose by the package derives from :class:`TripendError`.
Each specific class also derives from the builtin exception a caller would
naturally catch (``ValueError``, ``RuntimeError``, ``OSError``), so that
``except ValueError`` keeps working for code that does not know the package.

One class per kind of mistake: a caller's mistake is an ``ArgumentError`` (an
option outside its allowed set, an object of the wrong kind, e.g. a non-robot
where a :class:`~tripend_pin.CartPendulum` is expected: every public entry point
checks it with :func:`tripend_pin.model.check_robot`), a ``ParameterError`` (a
bad numeric value: a negative duration or tolerance, a weight that is not
positive definite), a ``ShapeError`` or a ``NonFiniteError``.  ``DesignError``,
``ControlError`` and ``SimulationError`` are kept for failures at run time (no
convergence, no stabilising solution, divergence).

=========================  ===========================================  ==================
class                      raised for                                   builtin base
=========================  ===========================================  ==================
``ParameterError``         non-physical or inconsistent parameters,     ``ValueError``
                           bad numeric settings (a negative duration
                           or tolerance, a count below its minimum,
                           weights not positive (semi)definite)
``URDFError``              unreadable file, malformed XML, wrong         ``ValueError``
                           topology, missing or invalid inertials
``ShapeError``             array argument with the wrong shape          ``ValueError``
``NonFiniteError``         NaN or inf in an array argument              ``ValueError``
``DesignError``            a boundary value problem that did not        ``RuntimeError``
                           converge (carries the solver result)
``ControlError``           a controller that fails at run time: no      ``ValueError``
                           stabilising Riccati solution, no balance
                           equilibrium, an unstable tuning
``SimulationError``        a simulation that fails at run time          ``RuntimeError``
``TrajectoryFileError``    corrupted, truncated or foreign trajectory   ``ValueError``
                           files
``ArgumentError``          an option outside its allowed values, or an  ``ValueError``,
                           argument of the wrong kind of object         ``TypeError``
``MissingDependencyError`` an optional package (IPython) not installed  ``ImportError``
``IdentificationError``    a measured record that cannot identify the   ``ValueError``
                           robot (NaN, non-monotone time, wrong
                           columns, too short, unexciting data,
                           physically impossible estimates)
``RepresentationError``    a robot the planar chain's closed form       ``ValueError``
                           (compiled code) does not reproduce
``ExportError``            a controller that cannot be exported: a      ``ValueError``
                           robot generated code cannot represent, an
                           output folder holding other files
=========================  ===========================================  ==================
"""

from __future__ import annotations

__all__ = [
    "TripendError",
    "ParameterError",
    "URDFError",
    "ShapeError",
    "NonFiniteError",
    "DesignError",
    "ControlError",
    "SimulationError",
    "TrajectoryFileError",
    "ArgumentError",
    "MissingDependencyError",
    "IdentificationError",
    "RepresentationError",
    "ExportError",
]


class TripendError(Exception):
    """Root of every exception raised on purpose by tripend-pin."""


class ParameterError(TripendError, ValueError):
    """Physical parameters are non-physical or inconsistent, or a numeric setting is out of range.

    E.g. a negative duration or tolerance, a count below its minimum, an LQR
    weight that is not symmetric positive (semi)definite.
    """


class URDFError(TripendError, ValueError):
    """A URDF file cannot be used as a planar pendulum on a cart."""


class ShapeError(TripendError, ValueError):
    """An array argument does not have the expected shape."""


class NonFiniteError(TripendError, ValueError):
    """An array argument contains NaN or infinite values."""


class DesignError(TripendError, RuntimeError):
    """A trajectory design (boundary value problem) failed at run time (did not converge).

    Bad design arguments are the caller's mistake: :class:`ParameterError`,
    :class:`ArgumentError`, :class:`ShapeError` or :class:`NonFiniteError`.

    Parameters
    ----------
    message : str
        The error message.
    result : object or None, optional
        Stored as the ``result`` attribute.

    Attributes
    ----------
    result : object or None
        The unconverged result (e.g. a :class:`tripend_pin.design.Maneuver`),
        when one exists, so that callers can inspect residuals.
    """

    def __init__(self, message: str, result: object | None = None) -> None:
        super().__init__(message)
        self.result = result


class ControlError(TripendError, ValueError):
    """A controller failed at run time (no stabilising Riccati solution, no balance equilibrium, unstable tuning).

    Bad weights, gains or references are the caller's mistake: :class:`ParameterError`,
    :class:`ShapeError`, :class:`NonFiniteError` or :class:`ArgumentError`.
    """


class SimulationError(TripendError, RuntimeError):
    """A simulation failed at run time (bad settings raise :class:`ArgumentError` / :class:`ParameterError`)."""


class TrajectoryFileError(TripendError, ValueError):
    """A trajectory file is corrupted, truncated, of another version or another robot."""


class ArgumentError(TripendError, ValueError, TypeError):
    """An argument outside its set of allowed values, or of the wrong kind of object.

    Raised for an unknown option name (e.g. ``kind`` of
    :meth:`tripend_pin.CartPendulum.to_relative`) and for an object of the wrong
    type (e.g. a ``dict`` given to :meth:`tripend_pin.CartPendulum.from_parameters`).
    Derives from both ``ValueError`` and ``TypeError`` so that code catching the
    builtin exception a plain Python function would raise keeps working.
    """


class MissingDependencyError(TripendError, ImportError):
    """An optional package needed by the function called is not installed (e.g. IPython for inline display)."""


class IdentificationError(TripendError, ValueError):
    """A measured record cannot identify the robot.

    Raised for NaN or inf samples, non-monotone time, a wrong column count, a record
    too short or not exciting enough (rank-deficient regressor), and estimates that
    are not physically consistent (non-positive masses or inertias, a centre of
    mass outside its link).
    """


class RepresentationError(TripendError, ValueError):
    """A robot whose model the planar chain's closed form (compiled code, generated code) does not reproduce."""


class ExportError(TripendError, ValueError):
    """A controller or sequence that cannot be exported as asked (see :mod:`tripend_pin.export`)."""
