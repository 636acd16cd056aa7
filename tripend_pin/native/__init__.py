"""The native engine: the planar chain's closed form and its integrations, compiled at run time.

* :mod:`~tripend_pin.native.closed_form`: the closed form's constants, checked against
  the robot's Pinocchio model (:func:`chain_constants`);
* :mod:`~tripend_pin.native.build`: the C library, built once per machine with the
  system's compiler (:func:`engine_library`);
* :mod:`~tripend_pin.native.engine`: :class:`ChainEngine` (dynamics, Jacobians, DOP853
  in double or extended precision, variational equations) and :func:`engine_for`;
* :mod:`~tripend_pin.native.plant`: the closed loop's pieces (:class:`PlantStep`, the
  simulator's RK4 with the command held; :class:`ScheduleLaw`, the TV-LQR law bit for bit;
  :class:`CascadeKernels`, the CEIC's balance equilibria; :class:`TaylorStep`, the EKF's
  prediction);
* :mod:`~tripend_pin.native.batch`: loops over a grid or a record (the Riccati equation's
  RK4, the identification's momentum regressors).

Pinocchio stays the reference and the general path: where :func:`engine_for` returns
None (no compiler, ``TRIPEND_NATIVE=0``, a robot the closed form does not reproduce)
the package computes with Pinocchio.  docs/native.md describes the engine and its tests.
"""

from .build import build_failure, engine_library, find_c_compiler, native_enabled
from .closed_form import REPRESENTATION_TOL, ChainConstants, chain_constants
from .engine import MAX_LINKS, ChainEngine, Integration, SeriesInput, engine_for
from .plant import GUARD_CODES, PLANT_INPUTS, CascadeKernels, PlantStep, ScheduleLaw, TaylorStep

__all__ = ["ChainConstants", "chain_constants", "REPRESENTATION_TOL", "ChainEngine", "Integration", "SeriesInput",
           "engine_for", "engine_library", "find_c_compiler", "native_enabled", "build_failure", "MAX_LINKS",
           "PlantStep", "ScheduleLaw", "CascadeKernels", "TaylorStep", "PLANT_INPUTS", "GUARD_CODES"]
