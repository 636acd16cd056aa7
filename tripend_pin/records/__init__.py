"""Record files of a rig: any layout (CSV, MATLAB ``.mat`` v5 / v7.3, ``.npz``) into the project's convention.

A :class:`RecordFormat` describes the files (which column is what, angle kind, sign, zero and
unit, a clamped or moving cart, measured rates, the sample time); :func:`read_record` reads
one or more files into a :class:`Record` of :class:`Piece` objects: time [s], the cart
position [m] and the absolute link angles [rad] from the upward vertical (counter-clockwise
positive, unwrapped), the applied cart acceleration and measured rates when recorded.
Several pieces (cells of a cell array, files, parts of a file split at time gaps) form one
record; some can be held out for validation.  A bad file raises
:class:`~tripend_pin.errors.IdentificationError` naming the file, the piece and the column.

Example (a TOML description of a clamped-cart free swing in a ``.mat`` cell array)::

    variables = ["train", "test"]   # two cell arrays of pieces
    held_out = ["test*"]
    clamped = true                  # no cart column, no input
    input = false                   # TOML has no null: false (or "") for "no column"
    time = "t"
    angles = ["th1", "th2", "th3"]
    angle_kind = "absolute"
    angle_sign = -1                 # clockwise positive
    angle_zero = "hanging"          # 0 is the hanging pose
    rates = ["dth1", "dth2", "dth3"]
"""

from .files import read_tables
from .format import MIN_SAMPLES, RecordFormat
from .record import Piece, Record, read_record

__all__ = ["RecordFormat", "Piece", "Record", "read_record", "read_tables", "MIN_SAMPLES"]
