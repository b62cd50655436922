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


def test_the_readme_quotes_the_main_jobs_line_as_it_prints(tmp_path, capsys):
    """The line the README shows for its main job is the one the command prints (the figures included)."""
    from spidersym.cli import main

    text = (REPO / "README.md").read_text()
    quoted = re.search(r"^ {4}(wrote out/incline30: .*)$", text, re.M).group(1)
    out = tmp_path / "incline30"
    assert main(["simulate", "--slope-deg", "30", "--cycles", "3", "--out", str(out), "--quiet", "--no-figures"]) == 0
    printed = capsys.readouterr().out.strip().replace(str(out), "out/incline30")
    assert printed == quoted


def test_the_readme_statics_example_prints_what_its_comment_says(capsys):
    code = next(b for b in BLOCKS if "solve_contact_forces" in b)
    exec(compile(code, "README.md", "exec"), {})
    first = capsys.readouterr().out.splitlines()[0]
    claimed = re.search(r"print\(r\.load_factor, r\.binding, r\.holds\)\s+# (.*)", code).group(1)
    lf, rest = first.split(" ", 1)
    claimed_lf, claimed_rest = claimed.split(" ", 1)
    assert round(float(lf), 2) == float(claimed_lf) and rest == claimed_rest
