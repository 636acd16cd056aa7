"""Rig record files: every layout reads to the same record and identifies the same model; bad files are named.

The records are made here: clamped-cart free swings of a seeded plant (the adjusted triple with
``J`` and ``d`` changed), read by 4096-count joint encoders, written in the layouts a rig's
software produces (CSV with a BOM, ``;`` and CRLF, MATLAB v5 cell arrays of structs or matrices,
MATLAB v7.3 (HDF5) as MATLAB lays it out, ``.npz``), in relative or absolute angles, rad, degrees
or counts, with the opposite sign and the zero at hanging.  The reference is the project's own CSV
(``t,u,x_c,phi_1..phi_n``, relative rad) of the same readings.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np
import pytest
import scipy.io as sio

from tripend_pin import CartPendulum, Parameters
from tripend_pin.cli import main
from tripend_pin.errors import IdentificationError, MissingDependencyError
from tripend_pin.identification import IdentificationSettings, fit_record, free_swings, identify_record
from tripend_pin.records import Piece, Record, RecordFormat, read_record

COUNTS = 4096
GRID = 2 * np.pi / COUNTS
N_LINKS = 3


@pytest.fixture(scope="module")
def plant():
    p = Parameters.preset("adjusted")
    return CartPendulum.from_parameters(p.replace(J=tuple(np.array(p.J) * (1.05, 0.97, 1.04)),
                                                  d=tuple(np.array(p.d) * (0.8, 1.3, 1.1))))


@pytest.fixture(scope="module")
def nominal():
    return CartPendulum.default()


@pytest.fixture(scope="module")
def swings(plant):
    rng = np.random.default_rng(11)
    return free_swings(plant, [np.pi + rng.uniform(-1.2, 1.2, N_LINKS) for _ in range(4)], 2.5, counts=COUNTS)


@pytest.fixture(scope="module")
def counts(swings):
    """The joint encoders' integer counts per piece (relative angles, hanging link 1 at pi)."""
    out = []
    for p in swings.pieces:
        rel = np.diff(np.concatenate([np.zeros((p.samples, 1)), p.q[:, 1:]], axis=1), axis=1)
        k = np.round(rel / GRID)
        np.testing.assert_allclose(k * GRID, rel, atol=1e-9)  # the readings lie on the grid
        out.append(k.astype(np.int64))
    return out


def _settings(plant):
    return IdentificationSettings(masses=plant.parameters.m, anchor_com=plant.parameters.a[-1])


def _canonical(tmp_path, swings, counts):
    paths = []
    for k, (p, c) in enumerate(zip(swings.pieces, counts)):
        path = tmp_path / f"piece{k + 1}.csv"
        rows = np.column_stack([p.t, np.zeros(p.samples), np.zeros(p.samples), c * GRID])
        np.savetxt(path, rows, delimiter=",", fmt="%.17g", header="t,u,x_c,phi_1,phi_2,phi_3", comments="")
        paths.append(path)
    return paths


def _absolute_rad(c):
    return np.cumsum(c * GRID, axis=1)  # link 1 hanging at pi (relative joint 1 reads pi)


LAYOUTS = ["csv-bom-semicolon-gaps-counts-ms", "mat5-cells-of-structs-deg-flipped-hanging", "mat5-cell-of-matrices",
           "mat73-cells-of-structs", "npz-absolute-counts-sample-time", "json-format-tsv"]


def _write_layout(layout, tmp_path, swings, counts):
    """Files of one layout and their format."""
    pieces = swings.pieces
    h = float(pieces[0].t[1] - pieces[0].t[0])
    if layout.startswith("csv"):
        lines = ["time_ms;enc1;enc2;enc3;temperature"]
        for k, (p, c) in enumerate(zip(pieces, counts)):
            t_ms = (p.t + 100.0 * k) * 1e3  # 100 s apart: one file, pieces split at the gaps
            lines += [f"{a:.17g};{b};{d};{e};21.5" for a, (b, d, e) in zip(t_ms, c)]
        path = tmp_path / "log.csv"
        path.write_bytes(("\ufeff" + "\r\n".join(lines) + "\r\n").encode("utf-8"))
        return [path], RecordFormat(time="time_ms", time_unit="ms", angles=("enc1", "enc2", "enc3"),
                                    angle_unit="counts", counts_per_rev=COUNTS, clamped=True, input=None)
    if layout.startswith(("mat5-cells-of-structs", "mat73")):
        cells = []
        for p, c in zip(pieces, counts):
            theta = _absolute_rad(c)
            # absolute angles, clockwise positive, zero at hanging, in degrees
            cells.append({"t": p.t, **{f"th{i + 1}": -np.degrees(theta[:, i] - np.pi) for i in range(N_LINKS)},
                          **{f"w{i + 1}": -np.degrees(p.v[:, i + 1]) for i in range(N_LINKS)}})
        fmt = RecordFormat(variables=("swings",), angles=("th1", "th2", "th3"), angle_kind="absolute",
                           angle_sign=-1, angle_zero="hanging", angle_unit="deg", rates=("w1", "w2", "w3"),
                           clamped=True, input=None)
        path = tmp_path / "swings.mat"
        if layout.startswith("mat5"):
            cell = np.empty((1, len(cells)), dtype=object)
            for k, c in enumerate(cells):
                cell[0, k] = c
            sio.savemat(path, {"swings": cell, "note": "free swings"})
        else:
            _write_mat73(path, {"swings": cells})
        return [path], fmt
    if layout == "mat5-cell-of-matrices":
        cell = np.empty((len(pieces), 1), dtype=object)
        for k, (p, c) in enumerate(zip(pieces, counts)):
            cell[k, 0] = np.column_stack([p.t, c * GRID])
        path = tmp_path / "matrices.mat"
        sio.savemat(path, {"data": cell})
        return [path], RecordFormat(variables=("data",), columns=("t", "phi_1", "phi_2", "phi_3"), clamped=True,
                                    input=None)
    if layout.startswith("npz"):
        path = tmp_path / "swings.npz"
        np.savez(path, **{f"p{k + 1}": np.cumsum(c, axis=1) for k, c in enumerate(counts)})  # absolute encoders
        return [path], RecordFormat(variables=tuple(f"p{k + 1}" for k in range(len(pieces))),
                                    columns=("a", "b", "c"), angles=("a", "b", "c"), angle_kind="absolute",
                                    angle_unit=f"counts:{COUNTS}", time=None, sample_time=h, clamped=True, input=None)
    if layout == "json-format-tsv":
        paths = []
        for k, (p, c) in enumerate(zip(pieces, counts)):
            path = tmp_path / f"run{k + 1}.tsv"
            rows = "\n".join("\t".join([f"{a:.17g}", *(f"{x:.17g}" for x in r)]) for a, r in zip(p.t, c * GRID))
            path.write_text("# logger v2\n# 1 kHz\nseconds\tj1\tj2\tj3\n" + rows + "\n")
            paths.append(path)
        spec = tmp_path / "format.json"
        spec.write_text(json.dumps({"time": "seconds", "angles": ["j1", "j2", "j3"], "clamped": True,
                                    "input": None}))
        return paths, RecordFormat.from_file(spec)
    raise AssertionError(layout)


def _write_mat73(path, tree):
    """A MATLAB v7.3 file as MATLAB writes it: HDF5 with a 512-byte header, column-major arrays, cells as references."""
    h5py = pytest.importorskip("h5py")
    with h5py.File(path, "w", userblock_size=512) as f:
        refs = f.create_group("#refs#")
        for name, cells in tree.items():
            handles = []
            for k, fields in enumerate(cells):
                g = refs.create_group(f"c{k}")
                g.attrs["MATLAB_class"] = np.bytes_("struct")
                for fname, col in fields.items():
                    d = g.create_dataset(fname, data=np.asarray(col, float)[None, :])  # N x 1 stored as 1 x N
                    d.attrs["MATLAB_class"] = np.bytes_("double")
                handles.append(g.ref)
            ds = f.create_dataset(name, data=np.array(handles, dtype=h5py.ref_dtype)[:, None])
            ds.attrs["MATLAB_class"] = np.bytes_("cell")
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: tripend-pin test HDF5 schema 1.00 .")


def test_canonical_csv_reads_the_swings(tmp_path, swings, counts):
    rec = read_record(_canonical(tmp_path, swings, counts))
    assert [p.name for p in rec.pieces] == [f"piece{k}.csv" for k in range(1, 5)]
    assert rec.held_out == ("piece4.csv",) and not rec.clamped  # the canonical layout has a cart column
    for p, s in zip(rec.pieces, swings.pieces):
        np.testing.assert_allclose(p.q, s.q, rtol=0, atol=1e-12)
        assert np.all(p.q[:, 0] == 0) and np.all(p.u == 0)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_every_layout_identifies_the_canonical_model(tmp_path, plant, nominal, swings, counts, layout):
    if layout.startswith("mat73"):
        pytest.importorskip("h5py")
    ref = fit_record(nominal, read_record(_canonical(tmp_path, swings, counts)), _settings(plant))
    paths, fmt = _write_layout(layout, tmp_path, swings, counts)
    rec = read_record(paths, fmt)
    assert len(rec.pieces) == 4 and rec.clamped and len(rec.held_out) == 1
    assert rec.held_out[0] == rec.pieces[-1].name
    for p, s in zip(rec.pieces, swings.pieces):
        np.testing.assert_allclose(p.q, s.q, rtol=0, atol=1e-11)
        np.testing.assert_allclose(p.t - p.t[0], s.t, rtol=0, atol=1e-9)
    fit = fit_record(nominal, rec, _settings(plant))
    np.testing.assert_allclose(fit.shape, ref.shape, rtol=1e-12, atol=0)
    a, b = fit.physical().parameters, ref.physical().parameters
    for name in ("a", "J", "d"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=0)


def test_measured_rates_are_read_in_the_convention(tmp_path, swings, counts):
    paths, fmt = _write_layout("mat5-cells-of-structs-deg-flipped-hanging", tmp_path, swings, counts)
    rec = read_record(paths, fmt)
    for p, s in zip(rec.pieces, swings.pieces):
        np.testing.assert_allclose(p.v[:, 1:], s.v[:, 1:], rtol=1e-13, atol=1e-13)
        assert np.all(p.v[:, 0] == 0)


def test_the_identified_free_swing_model_is_the_plant(plant, nominal, swings):
    """Clamped cart, no input: the link rows alone give the link parameters (weighed masses, top link's a)."""
    p = fit_record(nominal, swings, _settings(plant)).physical().parameters
    np.testing.assert_allclose(p.J, plant.parameters.J, rtol=0.02)
    np.testing.assert_allclose(p.a, plant.parameters.a, rtol=0.01)
    np.testing.assert_allclose(p.d, plant.parameters.d, rtol=0.15)


def test_held_out_pieces_by_name_and_pattern(tmp_path, swings, counts):
    paths = _canonical(tmp_path, swings, counts)
    assert read_record(paths, RecordFormat(held_out=("piece1.csv", "piece3*"))).held_out == ("piece1.csv",
                                                                                              "piece3.csv")
    assert read_record(paths, RecordFormat(held_out=())).held_out == ()
    with pytest.raises(IdentificationError, match="held-out piece 'test' matches none"):
        read_record(paths, RecordFormat(held_out=("test",)))
    with pytest.raises(IdentificationError, match="every piece is held out"):
        read_record(paths, RecordFormat(held_out=("piece*",)))


def test_format_files_toml_and_json(tmp_path):
    toml = tmp_path / "f.toml"
    toml.write_text('[record]\nclamped = true\ninput = false\nangles = ["a", "b"]\nangle_kind = "absolute"\n'
                    'angle_sign = [1, -1]\nangle_zero = "hanging"\nangle_unit = "counts"\ncounts_per_rev = 2000\n')
    fmt = RecordFormat.from_file(toml)
    assert fmt.clamped and fmt.cart is None and fmt.input is None and fmt.signs(2) == (1.0, -1.0)
    assert fmt.angle_scale == pytest.approx(2 * np.pi / 2000) and fmt.zeros(2) == (np.pi, np.pi)
    js = tmp_path / "f.json"
    js.write_text(json.dumps(fmt.to_dict()))
    assert RecordFormat.from_file(js) == fmt


BAD_FORMATS = [
    ('angle_unit = "grad"\n', "cannot parse the angle unit 'grad'"),
    ('angle_unit = "counts"\n', "needs a positive counts_per_rev"),
    ('time_unit = "min"\n', "cannot parse the time unit 'min'"),
    ('colour = "red"\n', "unknown record format field(s) colour"),
    ('angle_sign = [1, 2, 1]\n', "angle_sign must be one of"),
    ('time = false\n', "sample_time must be a positive number"),
    ('angle_kind = "sideways"\n', "angle_kind must be 'absolute' or 'relative'"),
    ('angles = [\n', "not a valid TOML record format"),
]


@pytest.mark.parametrize("text, msg", BAD_FORMATS)
def test_bad_format_files_name_the_file_and_field(tmp_path, text, msg):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(IdentificationError, match="bad.toml") as info:
        RecordFormat.from_file(path)
    assert msg in str(info.value)


def _lines(swings, counts, piece=0):
    p, c = swings.pieces[piece], counts[piece]
    return ["t,u,x_c,phi_1,phi_2,phi_3", *(",".join([f"{a:.17g}", "0", "0", *(f"{x:.17g}" for x in r)])
                                            for a, r in zip(p.t, c * GRID))]


BAD_FILES = {
    "missing column": (lambda ls: [ls[0].replace("phi_3", "phi3"), *ls[1:]],
                       RecordFormat(angles=("phi_1", "phi_2", "phi_3")), "bad.csv, piece bad.csv: no column 'phi_3'"),
    "unknown index": (lambda ls: ls, RecordFormat(time=9), "bad.csv, piece bad.csv: no column 9"),
    "NaN": (lambda ls: [*ls[:50], "0.049,0,0,3.1,nan,0", *ls[51:]], None,
            "bad.csv, piece bad.csv, column 'phi_2': NaN or inf at sample 49"),
    "non-monotone time": (lambda ls: [*ls[:50], ls[52], ls[51], *ls[53:]], None,
                          "bad.csv, piece bad.csv, column 't': time must increase strictly: sample 50"),
    "too short": (lambda ls: ls[:150], None, "bad.csv, piece bad.csv: record too short, 149 samples"),
    "short piece after a gap": (lambda ls: [*ls[:-100], *[f"{100 + k * 0.001!r},0,0,3.1,0,0" for k in range(50)]], None,
                                "bad.csv, piece bad.csv#2: record too short, 50 samples"),
    "absurd value": (lambda ls: [*ls[:20], "0.0195,0,0,1e308,0,0", *ls[21:]], None,
                     "bad.csv, piece bad.csv, column 'phi_1': absurd angle value 1e+308 at sample 19"),
    "absurd cart": (lambda ls: [*ls[:20], "0.0195,0,1e9,3.1,0,0", *ls[21:]], None,
                    "bad.csv, piece bad.csv, column 'x_c': absurd cart value 1e+09 at sample 19"),
    "non-numeric": (lambda ls: [*ls[:30], "0.0295,0,0,3.1,abc,0", *ls[31:]], None,
                    "bad.csv, piece bad.csv, column 'phi_2': non-numeric value 'abc' at sample 29"),
    "ragged row": (lambda ls: [*ls[:30], "0.0295,0,0,3.1", *ls[31:]], None,
                   "bad.csv: line 31 has 4 columns, the header 6"),
    "empty": (lambda ls: [], None, "bad.csv: empty record file"),
    "no angle columns": (lambda ls: [ls[0].replace("phi_", "a"), *ls[1:]], None, "no angle columns phi_1..phi_n"),
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_bad_files_name_file_piece_and_column(tmp_path, swings, counts, case):
    edit, fmt, msg = BAD_FILES[case]
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(edit(_lines(swings, counts))) + "\n")
    with pytest.raises(IdentificationError) as info:
        read_record(path, fmt)
    assert msg in str(info.value)


def test_bad_mat_files(tmp_path, swings, counts):
    p = swings.pieces[0]
    path = tmp_path / "m.mat"
    sio.savemat(path, {"data": np.column_stack([p.t, counts[0] * GRID])})
    with pytest.raises(IdentificationError, match=r"m.mat, data: a \d+ x 4 matrix needs its column names"):
        read_record(path, RecordFormat(clamped=True, input=None))
    with pytest.raises(IdentificationError, match="m.mat: no variable\\(s\\) 'swings' \\(the file has 'data'\\)"):
        read_record(path, RecordFormat(variables=("swings",), clamped=True, input=None))
    path.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(IdentificationError, match="m.mat: not a readable .mat file"):
        read_record(path)
    with pytest.raises(IdentificationError, match="no such file"):
        read_record(tmp_path / "missing.mat")
    with pytest.raises(IdentificationError, match="unknown record file type '.xlsx'"):
        (tmp_path / "a.xlsx").write_text("x")
        read_record(tmp_path / "a.xlsx")


def test_mat73_without_h5py_names_the_extra(tmp_path, swings, counts, monkeypatch):
    pytest.importorskip("h5py")
    paths, fmt = _write_layout("mat73-cells-of-structs", tmp_path, swings, counts)
    monkeypatch.setitem(sys.modules, "h5py", None)  # import h5py now fails
    with pytest.raises(MissingDependencyError, match=r"MATLAB v7.3 .*pip install 'tripend-pin\[mat73\]'"):
        read_record(paths, fmt)


def test_pieces_and_records_check_their_arrays():
    t = np.arange(300) * 1e-3
    with pytest.raises(IdentificationError, match="piece p: NaN or inf in q"):
        Piece("p", t, np.full((300, 4), np.nan))
    with pytest.raises(IdentificationError, match="piece p: time must increase strictly"):
        Piece("p", t[::-1], np.zeros((300, 4)))
    a, b = Piece("a", t, np.zeros((300, 4))), Piece("b", t, np.zeros((300, 3)))
    with pytest.raises(IdentificationError, match="different numbers of links"):
        Record((a, b))
    with pytest.raises(IdentificationError, match="piece names must be unique"):
        Record((a, a))


@pytest.mark.long
def test_cli_identify_mat_with_format(tmp_path, plant, nominal, swings, counts, capsys):
    paths, fmt = _write_layout("mat5-cells-of-structs-deg-flipped-hanging", tmp_path, swings, counts)
    spec = tmp_path / "rig.toml"
    spec.write_text("\n".join(f"{k} = {json.dumps(v)}" for k, v in fmt.to_dict().items() if v is not None) +
                    "\ninput = false\n")
    out = tmp_path / "params.json"
    masses = ",".join(repr(m) for m in plant.parameters.m)
    argv = ["identify", *map(str, paths), "--format", str(spec), "-o", str(out), "--masses", masses,
            "--anchor-com", repr(plant.parameters.a[-1])]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "4 piece(s)" in text and "clamped cart" in text and "held out swings.mat:swings[4]" in text
    assert "held-out prediction error" in text and (tmp_path / "params_validation.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "params_validation.json").read_text())
    assert summary["horizons"] == [0.1, 0.25, 0.5, 1.0] and summary["held_out"] == ["swings.mat:swings[4]"]
    assert all(e < 0.01 for e in summary["identified"]) and summary["nominal"][-1] > summary["identified"][-1]
    got = Parameters.from_dict(json.loads(out.read_text()))
    # the command is identify_record: friction model by held-out error, output-error refinement when it helps
    kept = identify_record(nominal, read_record(paths, fmt), _settings(plant))
    np.testing.assert_allclose(got.J, kept.identification.parameters.J, rtol=1e-12)
    assert summary["friction"] == kept.friction and summary["refined"] == kept.refined
    # a bad file: exit code 2, the message names it, nothing written
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(_lines(swings, counts)[:100]) + "\n")
    none = tmp_path / "none.json"
    assert main(["identify", str(bad), "-o", str(none)]) == 2 and not (tmp_path / "none_validation.png").exists()
    assert "bad.csv, piece bad.csv: record too short" in capsys.readouterr().err and not none.exists()
    assert main(["identify", *map(str, paths), "--format", str(spec), "--held-out", "nothing", "-o", str(none)]) == 2
    assert "held-out piece 'nothing' matches none" in capsys.readouterr().err and not none.exists()


def test_moving_cart_records_keep_the_input(tmp_path):
    t = np.arange(400) * 1e-3
    x_c, u = 0.1 * np.sin(t), -0.1 * np.sin(t)
    path = tmp_path / "moving.csv"
    rows = np.column_stack([t, u, x_c * 1e3, np.full(400, np.pi), np.zeros(400), np.zeros(400)])
    np.savetxt(path, rows, delimiter=",", header="t,u,x_mm,phi_1,phi_2,phi_3", comments="")
    rec = read_record(path, dataclasses.replace(RecordFormat(), cart="x_mm", cart_unit="mm"))
    p = rec.pieces[0]
    assert not rec.clamped and rec.held_out == ()
    np.testing.assert_allclose(p.q[:, 0], x_c, rtol=1e-15)
    np.testing.assert_array_equal(p.u, u)
    np.testing.assert_allclose(p.q[:, 1:], np.pi, rtol=1e-15)  # relative (pi, 0, 0): every link hanging


def test_fit_record_of_a_moving_cart_is_base_fit(tmp_path, plant, nominal):
    """One moving-cart piece written as the project's CSV: fit_record on the file is base_fit on the arrays."""
    from tripend_pin.identification import base_fit, record_of
    from tripend_pin.simulate import simulate

    class Shake:
        def acceleration(self, t, x):
            return 3.0 * np.sin(2.1 * t) + 2.0 * np.sin(5.3 * t)

    x0 = plant.hanging_state()
    x0[1:4] += (0.4, -0.3, 0.2)
    run = simulate(plant, Shake(), x0, 6.0, input="acceleration", rate=1000.0, limits=False)
    rec = record_of(run, plant)
    y = rec.y.copy()
    y[:, 1:] = np.round(y[:, 1:] / GRID) * GRID
    path = tmp_path / "moving.csv"
    np.savetxt(path, np.column_stack([rec.t, rec.u, y]), delimiter=",", fmt="%.17g",
               header="t,u,x_c,phi_1,phi_2,phi_3", comments="")
    for cart in ("measured", "input"):
        s = IdentificationSettings(masses=plant.parameters.m, anchor_com=plant.parameters.a[-1], cart_acceleration=cart)
        ref = base_fit(nominal, rec.t, y, rec.u, s)
        fit = fit_record(nominal, read_record(path), s)
        np.testing.assert_allclose(fit.shape, ref.shape, rtol=1e-12)
        np.testing.assert_allclose(fit.shape_cov, ref.shape_cov, rtol=1e-9)


TEXT_LAYOUTS = {
    "semicolon and decimal comma": ("t;a;b;c\n", ";", lambda v: f"{v:.17g}".replace(".", ","),
                                    dict(decimal=",")),
    "spaces": ("t a b c\n", " ", lambda v: f"{v:.17g}", {}),
    "utf-16 with a BOM": ("t,a,b,c\n", ",", lambda v: f"{v:.17g}", dict(encoding="utf-16")),
    "no header": ("", ",", lambda v: f"{v:.17g}", dict(columns=("t", "a", "b", "c"))),
}


@pytest.mark.parametrize("case", TEXT_LAYOUTS)
def test_text_layouts(tmp_path, swings, counts, case):
    head, sep, fmtv, opts = TEXT_LAYOUTS[case]
    p, c = swings.pieces[0], counts[0]
    body = "".join(sep.join(fmtv(v) for v in (t, *r)) + "\n" for t, r in zip(p.t, c * GRID))
    path = tmp_path / "x.txt"
    enc = opts.pop("encoding", "utf-8")
    path.write_bytes((head + body).encode(enc))
    fmt = RecordFormat(angles=("a", "b", "c"), clamped=True, input=None, **opts)
    got = read_record(path, fmt).pieces[0]
    np.testing.assert_allclose(got.q, p.q, rtol=0, atol=1e-12)


def test_mat_struct_of_structs_and_npz_columns(tmp_path, swings, counts):
    p0, p1 = swings.pieces[:2]
    runs = {f"run{k}": {"t": p.t, "a": c[:, 0] * GRID, "b": c[:, 1] * GRID, "c": c[:, 2] * GRID}
            for k, (p, c) in enumerate(zip((p0, p1), counts[:2]))}
    sio.savemat(tmp_path / "s.mat", {"log": runs})
    fmt = RecordFormat(variables=("log",), angles=("a", "b", "c"), clamped=True, input=None, held_out=())
    rec = read_record(tmp_path / "s.mat", fmt)
    assert [p.name for p in rec.pieces] == ["s.mat:log.run0", "s.mat:log.run1"]
    np.testing.assert_allclose(rec.pieces[1].q, p1.q, rtol=0, atol=1e-12)
    np.savez(tmp_path / "c.npz", t=p0.t, a=counts[0][:, 0] * GRID, b=counts[0][:, 1] * GRID, c=counts[0][:, 2] * GRID)
    one = read_record(tmp_path / "c.npz", dataclasses.replace(fmt, variables=()))
    assert [p.name for p in one.pieces] == ["c.npz"]
    np.testing.assert_allclose(one.pieces[0].q, p0.q, rtol=0, atol=1e-12)


def test_a_double_pendulum_from_its_own_file(tmp_path):
    """Any link count: a double pendulum's free swings in absolute degrees identify its links."""
    true = Parameters(l=(0.3, 0.35), a=(0.15, 0.16), m=(0.5, 0.4), J=(0.004, 0.005), d=(0.003, 0.001))
    plant = CartPendulum.from_parameters(true)
    rng = np.random.default_rng(2)
    rec = free_swings(plant, [np.pi + rng.uniform(-1.2, 1.2, 2) for _ in range(4)], 2.5, counts=COUNTS)
    paths = []
    for k, p in enumerate(rec.pieces):
        path = tmp_path / f"d{k}.csv"
        np.savetxt(path, np.column_stack([p.t, np.degrees(p.q[:, 1:])]), delimiter=",", fmt="%.17g",
                   header="t,link1_deg,link2_deg", comments="")
        paths.append(path)
    fmt = RecordFormat(angles=("link1_deg", "link2_deg"), angle_kind="absolute", angle_unit="deg", clamped=True,
                       input=None)
    robot = CartPendulum.from_parameters(true.replace(J=(0.003, 0.006), d=(0.001, 0.002)))  # the nominal guess
    p = fit_record(robot, read_record(paths, fmt), IdentificationSettings(masses=true.m)).physical().parameters
    np.testing.assert_allclose(p.J, true.J, rtol=0.01)
    np.testing.assert_allclose(p.a, true.a, rtol=0.01)
    np.testing.assert_allclose(p.d, true.d, rtol=0.1)
