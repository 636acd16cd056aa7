"""Documentation stays true: the API index is current and the tutorial runs."""

import importlib.util
import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_api_index_is_current():
    spec = importlib.util.spec_from_file_location("make_api", DOCS / "make_api.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert (DOCS / "api.md").read_text() == mod.render(), "run: python docs/make_api.py"


@pytest.mark.long
def test_tutorial_runs(tmp_path, monkeypatch):
    text = (DOCS / "tutorial.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 7
    code = "\n".join(blocks)
    seq_file = DOCS.parent / "trajectories" / "sequence.npz"
    # the same calls on shorter horizons: the shipped sequence instead of a 30 s design, 2 s of CEIC
    code = code.replace("full_sequence(robot, cycles=5)", f"trajio.load({str(seq_file)!r})")
    code = code.replace("robot.upright_state(), 60.0)", "robot.upright_state(), 2.0)")
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "docs/tutorial.md", "exec"), ns)
    assert ns["res"].success and (tmp_path / "ceic.html").exists()
    assert ns["run"].final_error < 1e-3
    assert not ns["res_exp"].success
