"""The examples that need nothing beyond the package run and say what they should."""

import subprocess
import sys

from .conftest import REPO


def test_himmelblau_example_prints_the_four_minima():
    out = subprocess.run(
        [sys.executable, REPO / "examples" / "python" / "himmelblau.py"],
        check=True, capture_output=True, text=True,
    ).stdout.splitlines()
    minima = [line for line in out if line.startswith("x = ")]
    assert len(minima) == 4, out
    for line in minima:
        assert float(line.split("f = ")[1]) < 1e-6, line
    assert "evaluations" in out[-1]
