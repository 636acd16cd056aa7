"""The exported C controller, compiled and called from Python (software in the loop).

:func:`compile_controller` builds the C export of a folder into a shared library
with the system's C compiler; :class:`CompiledController` loads it through
:mod:`ctypes` and follows the controller protocol (``force(t, x)``,
``acceleration(t, x)``), so that :func:`tripend_pin.simulate.simulate` runs the very
code the real-time target will run before it meets the rig.
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import as_vector
from ..errors import ExportError, MissingDependencyError
from ..native.build import C_FLAGS, compile_library, find_c_compiler
from .c_source import HEADER_NAME, SOURCE_NAME

__all__ = ["find_c_compiler", "compile_controller", "CompiledController", "C_FLAGS"]

def compile_controller(folder: str | os.PathLike, output: str | os.PathLike | None = None) -> Path:
    """Compile the C export in ``folder`` into a shared library.

    Parameters
    ----------
    folder : path-like
        A folder written by ``export(..., "c", folder)``.
    output : path-like, optional
        The library to write (default ``folder/libtripend_controller.so``, ``.dylib``
        on macOS); written under a temporary name, then renamed.

    Returns
    -------
    Path
        The library.

    Raises
    ------
    MissingDependencyError
        No C compiler on this system.
    ExportError
        ``folder`` holds no C export, or the compiler failed (its message included).
    """
    src = Path(folder) / SOURCE_NAME
    if not src.is_file() or not (Path(folder) / HEADER_NAME).is_file():
        raise ExportError(f"{folder}: no C export ({SOURCE_NAME} and {HEADER_NAME}) to compile")
    cc = find_c_compiler()
    if cc is None:
        raise MissingDependencyError("no C compiler found (set CC, or install one, e.g. Debian's gcc)")
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    out = Path(output) if output is not None else Path(folder) / f"libtripend_controller{suffix}"
    error = compile_library(cc, src, out)
    if error:
        raise ExportError(error)
    return out


class CompiledController:
    """The compiled ``tripend_control`` as a controller object.

    Parameters
    ----------
    library : path-like
        A library built by :func:`compile_controller`.

    Attributes
    ----------
    nx : int
        State dimension (``TRIPEND_NX`` of the library).
    duration : float
        ``TRIPEND_DURATION`` of the library [s].
    library : Path
        The library file.
    last_phase : int
        Phase index returned by the last call (-1 after the end, -2 for a non-finite input).

    Raises
    ------
    ExportError
        The library cannot be loaded or lacks ``tripend_control``.
    """

    def __init__(self, library: str | os.PathLike) -> None:
        try:
            self._lib = ctypes.CDLL(str(library))
            fn = self._lib.tripend_control
            nx = ctypes.c_int.in_dll(self._lib, "tripend_state_size").value
        except (OSError, AttributeError, ValueError) as exc:
            raise ExportError(f"{library}: not a compiled tripend controller ({exc})") from exc
        dp = ctypes.POINTER(ctypes.c_double)
        fn.argtypes = [ctypes.c_double, dp, dp, dp]
        fn.restype = ctypes.c_int
        self._fn = fn
        self.nx = int(nx)
        self.library = Path(library)
        self.duration = ctypes.c_double.in_dll(self._lib, "tripend_duration").value
        self._x = (ctypes.c_double * self.nx)()
        self._f = ctypes.c_double()
        self._u = ctypes.c_double()
        self.last_phase = 0

    def step(self, t: float, x: Any) -> tuple[int, float, float]:
        """One call of ``tripend_control``.

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State (report order, absolute angles).

        Returns
        -------
        phase : int
        force : float
            [N], saturated.
        acceleration : float
            [m/s^2], saturated.

        Raises
        ------
        ShapeError
            ``x`` of another size than ``nx``.
        """
        xv = np.asarray(x, dtype=float)
        if xv.shape != (self.nx,):
            xv = as_vector("x", x, self.nx)
        self._x[:] = xv.tolist()
        self.last_phase = self._fn(float(t), self._x, ctypes.byref(self._f), ctypes.byref(self._u))
        return self.last_phase, self._f.value, self._u.value

    def force(self, t: float, x: Any) -> float:
        """Saturated cart force [N] of the compiled step (controller protocol).

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State.
        """
        return self.step(t, x)[1]

    def acceleration(self, t: float, x: Any) -> float:
        """Saturated cart acceleration [m/s^2] of the compiled step (controller protocol).

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State.
        """
        return self.step(t, x)[2]
