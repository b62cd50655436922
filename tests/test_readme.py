"""The README's Python examples run as written."""

import re

import pytest
from conftest import REPO

BLOCKS = re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), re.S)


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_example_runs(code, capsys):
    exec(compile(code, "README.md", "exec"), {})


def test_readme_starts_with_the_two_commands():
    text = (REPO / "README.md").read_text()
    quick = text[text.index("## Quick start"):]
    commands = re.findall(r"```bash\n(.*?)\n```", quick, re.S)[:2]
    assert commands[0].startswith("python -m pip install -e . && spidersym simulate")
    assert commands[1] == 'python -m pip install -e ".[test]" && python -m pytest -q'
    ci = (REPO / ".ci" / "run").read_text()
    assert commands[1] in ci
