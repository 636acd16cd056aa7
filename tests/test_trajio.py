"""Trajectory files: exact round trips and refused corrupt files."""

import json
import zipfile

import numpy as np
import pytest

from tripend_pin import CartPendulum, Parameters, TrajectoryFileError, trajio
from tripend_pin.design.catalog import periodic_orbit
from tripend_pin.design.sequence import ManeuverSequence


@pytest.fixture(scope="module")
def orbit():
    return periodic_orbit(CartPendulum.default())


def test_maneuver_roundtrip_exact(orbit, tmp_path):
    path = trajio.save(orbit, tmp_path / "orbit.npz", settings={"command": "test"})
    back = trajio.load(path)
    assert np.array_equal(back.p, orbit.p)
    assert np.array_equal(back.x, orbit.x) and np.array_equal(back.u, orbit.u)
    ts = np.linspace(0, orbit.duration, 37)
    assert np.array_equal(back.states(ts), orbit.states(ts))
    assert back.settings == orbit.settings and back.periodic and back.robot.urdf_hash == orbit.robot.urdf_hash
    assert back.robot.parameters.allclose(orbit.robot.parameters)
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
    assert meta["version"] == trajio.FORMAT_VERSION and meta["info"]["command"] == "test"
    assert meta["robot"]["parameters"]["m"] == list(orbit.robot.parameters.m)


def test_sequence_and_record_roundtrip(orbit, tmp_path):
    seq = ManeuverSequence([orbit, orbit], ["a", "b"])
    assert np.max(seq.junction_errors()) < 1e-9
    back = trajio.load(trajio.save(seq, tmp_path / "seq.npz"))
    assert [p.name for p in back.phases] == ["a", "b"]
    assert np.array_equal(back.x, seq.x)
    rec = trajio.SimulationRecord(orbit.robot, orbit.t, orbit.x, orbit.u, np.full(orbit.t.size, np.nan), {"seed": 3})
    back = trajio.load(trajio.save(rec, tmp_path / "rec.npz"))
    assert np.array_equal(back.x, rec.x) and back.info["seed"] == 3


def _rewrite(path, out, edit):
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    edit(arrays)
    np.savez(out, **arrays)
    return out


def test_corrupt_files_rejected(orbit, tmp_path):
    path = trajio.save(orbit, tmp_path / "orbit.npz")
    data = path.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(TrajectoryFileError, match="truncated or corrupted"):
        trajio.load(tmp_path / "trunc.npz")

    def edit_p(a):
        a["phase0_p"] = a["phase0_p"] + 1e-12

    with pytest.raises(TrajectoryFileError, match="checksum mismatch"):
        trajio.load(_rewrite(path, tmp_path / "edited.npz", edit_p))

    def edit_version(a):
        meta = json.loads(str(a["meta"]))
        meta["version"] = 99
        a["meta"] = np.array(json.dumps(meta))

    with pytest.raises(TrajectoryFileError, match="version 99"):
        trajio.load(_rewrite(path, tmp_path / "version.npz", edit_version))
    other = CartPendulum.from_parameters(Parameters.preset("experimental"))
    with pytest.raises(TrajectoryFileError, match="another robot"):
        trajio.load(path, robot=other)
    with pytest.raises(TrajectoryFileError, match="not found"):
        trajio.load(tmp_path / "missing.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(TrajectoryFileError):
        trajio.load(tmp_path / "text.npz")
    with zipfile.ZipFile(tmp_path / "empty.npz", "w"):
        pass
    with pytest.raises(TrajectoryFileError, match="no meta"):
        trajio.load(tmp_path / "empty.npz")


def test_failed_save_leaves_no_file(orbit, tmp_path):
    target = tmp_path / "out.npz"
    with pytest.raises(TypeError):
        trajio.save(orbit, target, settings={"bad": object()})
    assert not target.exists() and list(tmp_path.iterdir()) == []
    with pytest.raises(TypeError, match="cannot save"):
        trajio.save(42, target)
    assert not target.exists()
