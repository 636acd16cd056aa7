"""Clamped-cart free swings of a simulated plant as a record of pieces (:func:`free_swings`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validate import as_count, positive
from ..errors import ArgumentError, IdentificationError
from ..model import CartPendulum, check_robot
from ..records import Piece, Record
from ..simulate import simulate

__all__ = ["free_swings"]


class _Clamped:
    """The clamped cart: zero cart acceleration at every instant."""

    def acceleration(self, t: float, x: np.ndarray) -> float:
        return 0.0


def free_swings(plant: CartPendulum, starts: Sequence[Any], duration: float, *, rate: float = 1000.0,
                counts: int | None = None, held_out: Sequence[str] | None = None) -> Record:
    """Free swings of ``plant`` with the cart clamped, one piece per release, as a rig would log them.

    Each piece starts at rest (or at the given rates) from one of ``starts`` and is sampled
    at ``rate``; with ``counts`` the joint angles are rounded to the grid of a
    ``counts``-per-revolution encoder on each joint (the relative angles), as a rig reads them.

    Parameters
    ----------
    plant : CartPendulum
        The simulated plant.
    starts : sequence of array_like
        Absolute link angles ``theta`` [rad] of each release (shape (n,)), or full link states
        ``[theta, theta_dot]`` (shape (2 n,)).
    duration : float
        Length of each piece [s].
    rate : float
        Sampling rate [Hz].
    counts : int, optional
        Encoder counts per revolution of the joint encoders (None: exact angles).
    held_out : sequence of str, optional
        Held-out piece names (``"swing 3"``); default the last fifth (:meth:`Record.of_pieces`).

    Returns
    -------
    Record
        Clamped, pieces ``"swing 1"``, ``"swing 2"``, ..., times from 0 in each, no input.

    Raises
    ------
    ArgumentError
        ``plant`` not a robot, a start of the wrong length.
    ParameterError
        A non-positive duration or rate, a count below 2.
    IdentificationError
        A simulation that failed.
    """
    check_robot(plant, "plant")
    positive("duration", duration)
    positive("rate", rate)
    grid = None if counts is None else 2 * np.pi / as_count("counts", counts, 2)
    n = plant.n_links
    pieces = []
    for k, start in enumerate(starts):
        s = np.asarray(start, float).ravel()
        if s.shape not in ((n,), (2 * n,)):
            raise ArgumentError(f"starts[{k}] must have {n} angles or {2 * n} angles and rates, got shape {s.shape}")
        x0 = np.zeros(plant.nx)
        x0[1:plant.nq] = s[:n]
        if s.size == 2 * n:
            x0[plant.nq + 1:] = s[n:]
        res = simulate(plant, _Clamped(), x0, duration, rate=rate, input="acceleration", limits=False)
        if not res.success:
            raise IdentificationError(f"free swing {k + 1} failed: {res.message}")
        q, v = res.x[:, :plant.nq], res.x[:, plant.nq:]
        if grid is not None:  # joint encoders read the relative angles
            rel = (q - plant.maps.phi) @ plant.maps.Tinv.T
            rel[:, 1:] = np.round(rel[:, 1:] / grid) * grid
            q = rel @ plant.maps.T.T + plant.maps.phi
        pieces.append(Piece(f"swing {k + 1}", res.t, q, None, v))
    return Record.of_pieces(pieces, held_out, clamped=True)
