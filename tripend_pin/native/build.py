"""Building the native engine with the system's C compiler, once per machine.

:func:`engine_library` compiles ``engine.c`` (with ``chain_core.inc``, ``dop853.inc`` and
``dop853_tableau.h``, shipped with the package) into a shared library in a cache folder
and loads it; the library's name carries a hash of the sources, the compiler and the
flags, so a changed source or compiler builds anew and concurrent processes build the
same file (each under a temporary name, then renamed).  Nothing is downloaded; without a
C compiler, or with ``TRIPEND_NATIVE=0`` in the environment, there is no library and the
package computes with Pinocchio.

The cache folder is ``$TRIPEND_NATIVE_CACHE``, else ``$XDG_CACHE_HOME/tripend-pin/native``,
else ``~/.cache/tripend-pin/native``; a folder that cannot be written falls back to a
temporary folder of the process.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["find_c_compiler", "C_FLAGS", "SOURCES", "cache_folder", "compile_library", "engine_library",
           "native_enabled", "build_failure"]

#: Flags of every compiled library: ISO C99 (no contraction into fused multiply-adds), no fast-math.
C_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")

#: The engine's source files (in this folder); ``engine.c`` includes the others.
SOURCES = ("engine.c", "chain_core.inc", "dop853.inc", "dop853_tableau.h", "plant.inc")

_HERE = Path(__file__).resolve().parent
_state: dict[str, object] = {}


def find_c_compiler() -> str | None:
    """The system's C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the path (None when there is none).

    Returns
    -------
    str or None
    """
    for name in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        found = shutil.which(name)
        if found:
            return found
    return None


def native_enabled() -> bool:
    """False when ``TRIPEND_NATIVE`` is ``0``, ``off``, ``false`` or ``no`` (the Pinocchio path only).

    Returns
    -------
    bool
    """
    return os.environ.get("TRIPEND_NATIVE", "1").strip().lower() not in ("0", "off", "false", "no")


def cache_folder() -> Path:
    """The folder of the compiled libraries (module docstring).

    Returns
    -------
    Path
    """
    if os.environ.get("TRIPEND_NATIVE_CACHE"):
        return Path(os.environ["TRIPEND_NATIVE_CACHE"])
    base = Path(os.environ["XDG_CACHE_HOME"]) if os.environ.get("XDG_CACHE_HOME") else Path.home() / ".cache"
    return base / "tripend-pin" / "native"


def _digest(cc: str) -> str:
    h = hashlib.sha256()
    for name in SOURCES:
        h.update(name.encode() + b"\0" + (_HERE / name).read_bytes() + b"\0")
    h.update(" ".join((os.path.realpath(cc), *C_FLAGS, platform.machine(), sys.platform)).encode())
    return h.hexdigest()[:20]


def compile_library(cc: str, source: Path, out: Path) -> str:
    """Compile ``source`` into the shared library ``out`` (a temporary name, then renamed).

    Parameters
    ----------
    cc : str
        The compiler (:func:`find_c_compiler`).
    source : Path
        The C file; its folder is on the include path.
    out : Path
        The library to write; its folder is created.

    Returns
    -------
    str
        The compiler's error output on failure, "" on success (``out`` is then whole).
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    os.close(fd)
    try:
        proc = subprocess.run([cc, *C_FLAGS, "-o", tmp, str(source), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            return f"{cc} failed on {source} (exit {proc.returncode}):\n{proc.stderr[-2000:]}"
        os.replace(tmp, out)
        return ""
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def engine_library() -> ctypes.CDLL | None:
    """The loaded engine library, compiled on first use (None without a compiler or when disabled).

    Returns
    -------
    ctypes.CDLL or None
        None when :func:`native_enabled` is False, there is no C compiler, or compiling or
        loading failed (:func:`build_failure` says why); the result is kept for the process.
    """
    if not native_enabled():
        return None
    if "lib" in _state:
        return _state["lib"]  # type: ignore[return-value]
    lib: ctypes.CDLL | None = None
    cc = find_c_compiler()
    if cc is None:
        _state["why"] = "no C compiler (set CC, or install one, e.g. Debian's gcc)"
    else:
        suffix = ".dylib" if sys.platform == "darwin" else ".so"
        name = f"libtripend_engine-{_digest(cc)}{suffix}"
        for folder in (cache_folder(), Path(tempfile.gettempdir()) / f"tripend-pin-native-{os.getpid()}"):
            out = folder / name
            try:
                if not out.is_file():
                    error = compile_library(cc, _HERE / "engine.c", out)
                    if error:
                        raise OSError(error)
                lib = ctypes.CDLL(str(out))
                _state["why"] = ""
                break
            except OSError as exc:
                _state["why"] = f"{out}: {exc}"
    _state["lib"] = lib
    return lib


def build_failure() -> str:
    """Why :func:`engine_library` has no library ("" when it has one or was not asked yet).

    Returns
    -------
    str
    """
    if not native_enabled():
        return "disabled by TRIPEND_NATIVE"
    return str(_state.get("why", ""))
