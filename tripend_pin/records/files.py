"""Readers of record files into named tables of columns: CSV, MATLAB ``.mat`` (v5 and v7.3), ``.npz``.

Each reader returns the file's pieces as ``(path, table, order)``: ``path`` the piece's place
in the file (``""`` for the whole file, ``"train[2]"`` for the second cell of a variable
``train``), ``table`` its columns by name (1-D arrays, strings for CSV) and ``order`` the
column names in file order (for columns given by index).
"""

from __future__ import annotations

import csv
import os
from typing import Any

import numpy as np

from ..errors import IdentificationError, MissingDependencyError
from .format import RecordFormat

__all__ = ["read_tables", "Table"]

Table = tuple[str, dict[str, np.ndarray], list[str]]

_DELIMITERS = (",", ";", "\t", "|")


def read_tables(path: str | os.PathLike, fmt: RecordFormat) -> list[Table]:
    """The pieces of one record file as tables of columns (the reader is chosen by the file's extension).

    Parameters
    ----------
    path : str or path-like
        ``.csv`` / ``.txt`` / ``.tsv`` / ``.dat`` (text), ``.mat`` or ``.npz``.
    fmt : RecordFormat
        Separator, header and variables of the file.

    Returns
    -------
    list of (str, dict of str to ndarray, list of str)

    Raises
    ------
    IdentificationError
        An unreadable file, an unknown extension, rows of the wrong length, missing variables.
    MissingDependencyError
        A MATLAB v7.3 file without h5py installed (the ``mat73`` extra).
    """
    src = os.fspath(path)
    ext = os.path.splitext(src)[1].lower()
    if not os.path.isfile(src):
        raise IdentificationError(f"cannot read record {src}: no such file")
    if ext == ".mat":
        return _read_mat(src, fmt)
    if ext == ".npz":
        return _read_npz(src, fmt)
    if ext in (".csv", ".txt", ".tsv", ".dat", ""):
        return [_read_text(src, fmt)]
    raise IdentificationError(f"{src}: unknown record file type {ext!r} (.csv, .txt, .tsv, .dat, .mat or .npz)")


# ---------------------------------------------------------------- text
def _decode(src: str, raw: bytes) -> str:
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return raw.decode("utf-16")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [c.strip() for c in next(csv.reader([line], delimiter=delimiter))]


def _read_text(src: str, fmt: RecordFormat) -> Table:
    try:
        with open(src, "rb") as fh:
            text = _decode(src, fh.read())
    except OSError as exc:
        raise IdentificationError(f"cannot read record {src}: {exc}") from exc
    numbered = [(k + 1, ln) for k, ln in enumerate(text.splitlines())][fmt.skip_rows:]
    numbered = [(k, ln) for k, ln in numbered if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise IdentificationError(f"{src}: empty record file")
    first = numbered[0][1]
    delimiter = fmt.delimiter
    if delimiter is None:
        counts = {d: first.count(d) for d in _DELIMITERS}
        best = max(counts, key=lambda d: counts[d])
        delimiter = best if counts[best] > 0 else None
    if delimiter == "," and fmt.decimal == ",":
        raise IdentificationError(f"{src}: ',' cannot be both the separator and the decimal mark (set delimiter)")
    if fmt.columns is None:
        names = [c.strip().strip('"').strip("'") for c in _split(first, delimiter)]
        body = numbered[1:]
    else:
        names, body = list(fmt.columns), numbered
    rows = [_split(ln, delimiter) for _, ln in body]
    width = len(names)
    if names and names[-1] == "":  # a trailing separator on every line
        names = names[:-1]
        rows = [r[:-1] if len(r) == width and r[-1] == "" else r for r in rows]
        width -= 1
    for (line, _), r in zip(body, rows):
        if len(r) != width:
            raise IdentificationError(f"{src}: line {line} has {len(r)} columns, the header {width}")
    dup = sorted({c for c in names if names.count(c) > 1})
    if dup:
        raise IdentificationError(f"{src}: column name(s) {', '.join(map(repr, dup))} appear more than once")
    cells = np.array(rows, dtype=str).reshape(len(rows), width)
    if fmt.decimal == ",":
        cells = np.char.replace(cells, ",", ".")
    table = {c: cells[:, j] for j, c in enumerate(names)}
    return "", table, names


# ---------------------------------------------------------------- trees (.mat, .npz)
def _read_npz(src: str, fmt: RecordFormat) -> list[Table]:
    try:
        with np.load(src, allow_pickle=False) as z:
            tree: dict[str, Any] = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise IdentificationError(f"{src}: not a readable .npz file: {exc}") from exc
    return _tables_of(src, tree, fmt)


def _is_mat73(src: str) -> bool:
    with open(src, "rb") as fh:
        head = fh.read(512 + 8)
    return head.startswith(b"MATLAB 7.3") or head[512:520] == b"\x89HDF\r\n\x1a\n" or head[:8] == b"\x89HDF\r\n\x1a\n"


def _read_mat(src: str, fmt: RecordFormat) -> list[Table]:
    from scipy.io import loadmat

    if _is_mat73(src):
        return _tables_of(src, _read_mat73(src), fmt)
    try:
        data = loadmat(src, simplify_cells=True)
    except RuntimeError:  # scipy refuses a v7.3 file the header check missed (a RuntimeError subclass)
        return _tables_of(src, _read_mat73(src), fmt)
    except (ValueError, OSError, TypeError, IndexError, EOFError) as exc:
        raise IdentificationError(f"{src}: not a readable .mat file: {exc}") from exc
    return _tables_of(src, {k: v for k, v in data.items() if not k.startswith("__")}, fmt)


def _read_mat73(src: str) -> dict[str, Any]:
    try:
        import h5py
    except ImportError:
        raise MissingDependencyError(f"{src} is a MATLAB v7.3 (HDF5) file: reading it needs h5py, "
                                     f"pip install 'tripend-pin[mat73]' (or pip install h5py)") from None
    try:
        with h5py.File(src, "r") as f:
            return {k: _h5_node(f, f[k], h5py) for k in f.keys() if not k.startswith("#")}
    except OSError as exc:
        raise IdentificationError(f"{src}: not a readable MATLAB v7.3 file: {exc}") from exc


def _h5_node(f: Any, obj: Any, h5py: Any) -> Any:
    """An HDF5 object of a v7.3 file as the tree ``loadmat(simplify_cells=True)`` gives (dict, list, array)."""
    if isinstance(obj, h5py.Group):
        return {k: _h5_node(f, obj[k], h5py) for k in obj.keys() if not k.startswith("#")}
    cls = obj.attrs.get("MATLAB_class", b"double")
    cls = cls.decode() if isinstance(cls, bytes) else str(cls)
    if obj.attrs.get("MATLAB_empty", 0):
        return np.zeros(0)
    value = obj[()]
    if obj.dtype == h5py.ref_dtype or cls == "cell":
        return [_h5_node(f, f[r], h5py) for r in np.asarray(value).ravel()]
    if cls == "char":
        return "".join(map(chr, np.asarray(value).ravel()))
    arr = np.asarray(value).T  # MATLAB stores column-major: the HDF5 dataset is the transpose
    return np.squeeze(arr) if arr.ndim == 2 and 1 in arr.shape else arr


def _is_vector(v: Any) -> bool:
    return isinstance(v, np.ndarray) and v.dtype.kind in "biuf" and np.squeeze(v).ndim == 1 and v.size > 1


def _is_matrix(v: Any) -> bool:
    return isinstance(v, np.ndarray) and v.dtype.kind in "biuf" and v.ndim == 2 and min(v.shape) > 1


def _tables_of(src: str, tree: dict[str, Any], fmt: RecordFormat) -> list[Table]:
    if fmt.variables:
        missing = [v for v in fmt.variables if v not in tree]
        if missing:
            raise IdentificationError(f"{src}: no variable(s) {', '.join(map(repr, missing))} (the file has "
                                      f"{', '.join(map(repr, tree)) or 'none'})")
        roots = [(v, tree[v]) for v in fmt.variables]
    else:
        roots = [("", tree)]
    out: list[Table] = []
    for name, node in roots:
        _collect(src, name, node, fmt, out)
    if not out:
        raise IdentificationError(f"{src}: no record found (no vectors, matrices or cells of them)")
    return out


def _collect(src: str, path: str, node: Any, fmt: RecordFormat, out: list[Table]) -> None:
    """Append the pieces of ``node`` (a struct / dict, a cell / list, a matrix) to ``out``."""
    if isinstance(node, np.ndarray) and node.dtype == object:
        node = list(node.ravel(order="F"))
    if isinstance(node, dict):
        vectors = {k: np.ravel(v) for k, v in node.items() if _is_vector(v)}
        if vectors:
            out.append((path, vectors, list(vectors)))
            return
        nested = [k for k, v in node.items()
                  if isinstance(v, (dict, list)) or _is_matrix(v) or (isinstance(v, np.ndarray) and v.dtype == object)]
        for k in nested:
            _collect(src, f"{path}.{k}" if path else k, node[k], fmt, out)
        return
    if isinstance(node, list):
        for k, item in enumerate(node):
            _collect(src, f"{path}[{k + 1}]", item, fmt, out)
        return
    if _is_matrix(node):
        cols = fmt.columns
        where = f"{src}, {path or 'the matrix'}"
        if cols is None:
            raise IdentificationError(f"{where}: a {node.shape[0]} x {node.shape[1]} matrix needs its column names "
                                      f"(columns = [...] in the record format)")
        m = node if node.shape[1] == len(cols) else node.T if node.shape[0] == len(cols) else None
        if m is None:
            raise IdentificationError(f"{where}: {len(cols)} column names for a {node.shape[0]} x {node.shape[1]} "
                                      f"matrix")
        out.append((path, {c: m[:, j] for j, c in enumerate(cols)}, list(cols)))
