"""A record's identification with the friction model chosen by held-out error (:func:`identify_record`).

The friction of a real bearing is viscous plus a velocity-independent (Coulomb) part; a
model with both has ``n`` more parameters, which an equation-error fit always takes up.
Whether they predict better is decided on the record's held-out pieces: with
``IdentificationSettings(friction="auto")`` (the default) both models are fitted
(:func:`~tripend_pin.identification.fit_record` under the settings' convention) and
validated (:func:`~tripend_pin.identification.validate`), and the Coulomb model is kept
when its median prediction error at the longest horizon is smaller than the viscous
model's by more than :data:`COULOMB_GAIN` (2 %; a tie goes to the model with fewer
parameters).  ``"viscous"`` or ``"coulomb"`` fit that model only.

On a clamped-cart record the kept model is then refined by the simulation error
(:func:`~tripend_pin.identification.refinement.refine`, ``IdentificationSettings.refine``) and the
refined model replaces it when it predicts the held-out pieces better at the longest horizon.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import ArgumentError, IdentificationError
from ..model import CartPendulum, check_robot
from ..records import Record
from .refinement import RefinementSettings, refine
from .settings import IdentificationSettings
from .solver import BaseFit, Identification, fit_record
from .validation import Validation, ValidationSettings, validate

__all__ = ["RecordIdentification", "identify_record", "COULOMB_GAIN"]

#: Relative decrease of the held-out error at the longest horizon that the Coulomb model must bring
#: to be kept over the viscous one (``friction="auto"``).
COULOMB_GAIN = 0.02


@dataclasses.dataclass(frozen=True)
class RecordIdentification:
    """Result of :func:`identify_record`.

    Attributes
    ----------
    identification : Identification
        The kept model's identification (its ``parameters`` carry ``c`` with the Coulomb model).
    validation : Validation or None
        Its held-out validation against the nominal robot (None without held-out pieces).
    friction : {"viscous", "coulomb"}
        The friction model kept.
    compared : dict of str to float
        Each fitted model's median held-out error at the longest horizon [rad] (empty without
        held-out pieces; a model whose fit failed is missing): ``"viscous"``, ``"coulomb"``
        (equation error) and ``"refined"`` (the kept model after the refinement, when it ran).
    refined : bool
        The kept model is the refined one.
    """

    identification: Identification
    validation: Validation | None
    friction: str
    compared: dict[str, float]
    refined: bool = False

    def summary(self) -> str:
        """One line: the friction model kept and why.

        Returns
        -------
        str
        """
        if not self.compared:
            return f"friction model: {self.friction}"
        h = "" if self.validation is None else f" at {self.validation.horizons[-1]:g} s"
        errs = ", ".join(f"{k} {v:.5f} rad" for k, v in self.compared.items())
        how = "output-error refined" if self.refined else "equation error"
        return f"friction model: {self.friction}, {how} (held-out error{h}: {errs})"


def identify_record(robot: CartPendulum, record: Record, settings: IdentificationSettings | None = None,
                    validation: ValidationSettings | None = None,
                    refinement: RefinementSettings | None = None) -> RecordIdentification:
    """Identify the link parameters from a record, choosing the friction model by held-out error.

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot (lengths, masses and anchor unless ``settings`` gives them); also the
        nominal model of the validation.
    record : tripend_pin.records.Record
        The record; the pieces not held out are fitted, the held-out ones validate.
    settings : IdentificationSettings, optional
        ``friction`` picks the model (module docstring); the rest as :func:`fit_record`.
    validation : ValidationSettings, optional
        Settings of the validation.
    refinement : RefinementSettings, optional
        Settings of the output-error refinement (``settings.refine``).

    Returns
    -------
    RecordIdentification

    Raises
    ------
    ArgumentError
        ``robot`` not a robot, ``record`` not a Record, bad settings.
    ParameterError
        A bad identification setting.
    IdentificationError
        As :func:`fit_record` (the viscous fit's error when both fail), or held-out pieces too
        short for the validation.
    """
    check_robot(robot)
    s = IdentificationSettings() if settings is None else settings
    if not isinstance(s, IdentificationSettings):
        raise ArgumentError(f"settings must be an IdentificationSettings, got {type(s).__name__}")
    s.resolve(robot)
    if not isinstance(record, Record):
        raise ArgumentError(f"record must be a tripend_pin.records.Record, got {type(record).__name__}")
    held_out = bool(record.held_out)
    models = ("viscous", "coulomb") if s.friction == "auto" and held_out else \
        ("coulomb",) if s.friction == "coulomb" else ("viscous",)
    fits: dict[str, tuple[BaseFit, Identification, Validation | None]] = {}
    first: IdentificationError | None = None
    for model in models:
        try:
            base = fit_record(robot, record, dataclasses.replace(s, friction=model))
            ident = base.physical()
        except IdentificationError as exc:
            first = first or exc
            continue
        fits[model] = (base, ident, validate(ident.parameters, record, robot, validation) if held_out else None)
    if not fits:
        assert first is not None
        raise first
    compared = {k: float(v.error[-1]) for k, (_, _, v) in fits.items() if v is not None}
    best = next(iter(fits))
    if len(compared) == 2 and compared["coulomb"] < (1.0 - COULOMB_GAIN) * compared["viscous"]:
        best = "coulomb"
    base, ident, check = fits[best]
    if not (s.refine and held_out and record.clamped and check is not None):
        return RecordIdentification(ident, check, best, compared)
    try:
        better = refine(robot, record, base, refinement).physical()
    except (IdentificationError, np.linalg.LinAlgError):  # no refinement: the equation-error model stands
        return RecordIdentification(ident, check, best, compared)
    check_r = validate(better.parameters, record, robot, validation)
    compared["refined"] = float(check_r.error[-1])
    if check_r.error[-1] < check.error[-1]:
        return RecordIdentification(better, check_r, best, compared, refined=True)
    return RecordIdentification(ident, check, best, compared)
