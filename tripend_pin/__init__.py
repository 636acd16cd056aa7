"""tripend-pin: a triple (or n-link) pendulum on a cart, modelled with Pinocchio.

Everything public speaks the convention of the report: generalised coordinates
``q = [x_c, theta_1, ..., theta_n]`` with absolute link angles from the upward
vertical, positive counter-clockwise, and the state ``x = [q; dq/dt]``.
See ``docs/conventions.md``.
"""

from .errors import (
    ArgumentError,
    ControlError,
    DesignError,
    ExportError,
    IdentificationError,
    MissingDependencyError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    SimulationError,
    TrajectoryFileError,
    TripendError,
    URDFError,
)
from .estimation import EKF
from .model import CartPendulum
from .parameters import Parameters
from .sensors import Sensors
from .urdf import generate_urdf

__version__ = "0.1.0"

__all__ = [
    "CartPendulum",
    "Parameters",
    "generate_urdf",
    "Sensors",
    "EKF",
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
    "ExportError",
    "__version__",
]
