"""Every Python code block of the README and docs/python.md runs as it is
written, each file's blocks in order in one namespace."""

import re

import pytest

from .conftest import REPO

DOCS = ["README.md", "docs/python.md"]


def python_blocks(path):
    text = (REPO / path).read_text()
    return [
        (text[: m.start()].count("\n") + 2, m.group(1))
        for m in re.finditer(r"```python\n(.*?)```", text, re.S)
    ]


@pytest.mark.parametrize("path", DOCS)
def test_python_blocks_run(path, capsys):
    blocks = python_blocks(path)
    assert blocks, f"{path} has no Python block"
    namespace: dict[str, object] = {}
    for line, code in blocks:
        exec(compile(code, f"{path}:{line}", "exec"), namespace)
