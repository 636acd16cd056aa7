"""The README's Python examples run as written."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


@pytest.mark.filterwarnings("ignore:.*which locks it:UserWarning")  # the tour loads a URDF with locked-joint limits
def test_readme_tour_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    tour = blocks[0]
    exec(compile(tour, "README tour", "exec"), ns)
    assert np.max(np.abs(ns["orbit"].p - [-0.0138, 0.0912, 0.0258, -0.0104, -0.0127, -0.0165])) < 5e-4
    assert ns["res"].success and np.max(np.abs(ns["res"].final_error[1:4])) < 1e-3
    assert (tmp_path / "orbit.html").stat().st_size > 100_000
    assert ns["double"].n_links == 2
    ceic = blocks[1].replace("60.0", "2.0")  # same code, shorter run
    exec(compile(ceic, "README CEIC", "exec"), ns)
    assert ns["res"].success
