"""The planar chain's closed form that generated code evaluates, for the export.

The closed form and its constants live in :mod:`tripend_pin.native.closed_form`
(the compiled engine evaluates the same model); :func:`chain_constants` here refuses a
robot the generated code cannot represent with :class:`~tripend_pin.errors.ExportError`.
"""

from __future__ import annotations

from ..errors import ExportError, RepresentationError
from ..model import CartPendulum
from ..native.closed_form import REPRESENTATION_TOL, ChainConstants, chain_constants as _closed_form_constants

__all__ = ["ChainConstants", "chain_constants", "REPRESENTATION_TOL"]


def chain_constants(robot: CartPendulum, probes: int = 16, seed: int = 0) -> ChainConstants:
    """The closed-form constants of ``robot`` for generated code, checked against its Pinocchio model.

    Parameters
    ----------
    robot : CartPendulum
        The controller's model.
    probes : int, optional
        Number of random states (seeded) at which the closed form's cart force is
        compared with :meth:`~tripend_pin.model.CartPendulum.cart_force`.
    seed : int, optional
        Seed of the probe states.

    Returns
    -------
    ChainConstants

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ExportError
        The robot has a feature the generated code cannot represent
        (:func:`tripend_pin.native.closed_form.chain_constants`).
    """
    try:
        return _closed_form_constants(robot, probes, seed)
    except RepresentationError as exc:
        raise ExportError(str(exc)) from exc
