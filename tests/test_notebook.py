"""docs/tutorial.ipynb runs in a real Jupyter kernel, fast, offline and without writing files."""

import json
import re
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="pip install -e '.[test]' (nbformat, nbclient, ipykernel)")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOK = Path(__file__).resolve().parent.parent / "docs" / "tutorial.ipynb"
TIME_LIMIT = 300.0  # [s] whole notebook; it takes about 10 s


def test_notebook_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.outputs == [] and c.execution_count is None for c in code)


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """The notebook run by this interpreter's ipykernel, in an empty folder with its own TMPDIR."""
    root = tmp_path_factory.mktemp("notebook")
    cwd, tmp, kernels = root / "cwd", root / "tmp", root / "jupyter" / "kernels" / "tripend-test"
    for folder in (cwd, tmp, kernels):
        folder.mkdir(parents=True)
    # A kernel spec of our own (first on JUPYTER_PATH): the kernel is this Python, whatever
    # "python3" kernels the user has installed.
    (kernels / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "tripend-pin tests", "language": "python",
        "env": {"TMPDIR": str(tmp)},  # tempfile.mkdtemp in the notebook goes there
    }))
    mp = pytest.MonkeyPatch()
    mp.setenv("JUPYTER_PATH", str(root / "jupyter"))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="tripend-test", timeout=TIME_LIMIT,
                                     resources={"metadata": {"path": str(cwd)}})
    start = time.perf_counter()
    try:
        client.execute()  # raises CellExecutionError on the first failing cell
    finally:
        mp.undo()
    return nb, time.perf_counter() - start, cwd, tmp


def _stdout(nb):
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs
                   if o.output_type == "stream" and o.name == "stdout")


@pytest.mark.long
def test_notebook_runs_without_errors_within_the_time_limit(executed):
    nb, elapsed, cwd, tmp = executed
    assert elapsed < TIME_LIMIT
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    # The only text on stderr: the warnings about example-robot-data's locking joint limits.
    stderr = "".join(o.text for o in outputs if o.output_type == "stream" and o.name == "stderr")
    assert re.findall(r"joint '(\w+)' has <limit lower=0 upper=0>", stderr) == ["joint1", "joint2"]
    # Nothing written into the working folder, and the temporary folder removed by the last cell.
    assert list(cwd.iterdir()) == [] and list(tmp.iterdir()) == []


@pytest.mark.long
def test_notebook_prints_the_reports_numbers(executed):
    text = _stdout(executed[0])
    p = [float(x) for x in re.search(r"p\* = \[([^\]]+)\]", text).group(1).split()]
    assert p == pytest.approx([-0.0138, 0.0912, 0.0258, -0.0104, -0.0127, -0.0165], abs=1e-4)
    assert float(re.search(r"boundary error: (\S+)", text).group(1)) < 1e-6
    assert float(re.search(r"largest closed-loop Floquet multiplier: (\S+)", text).group(1)) < 1.0
    assert "success: True" in text
    assert float(re.search(r"final angle error: (\S+)", text).group(1)) < 1e-3


@pytest.mark.long
def test_notebook_shows_the_replay_and_the_figures_inline(executed):
    nb = executed[0]
    data = [o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs
            if o.output_type == "execute_result"]
    replays = [d["text/html"] for d in data if "tripend-replay" in d.get("text/html", "")]
    assert len(replays) == 1 and "srcdoc=" in replays[0] and "MeshCat.Viewer" in replays[0]
    figures = [d for d in data if "tripend-replay" not in d.get("text/html", "")]
    pngs = sum(d.get("text/html", "").count("data:image/png;base64,") + ("image/png" in d) for d in figures)
    assert pngs == 3  # links and cart of the simulation, the gains
