import csv
import io
import json
import subprocess
import sys

import pytest
from conftest import DATA

from spidersym import __version__
from spidersym.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_mobility_csv_equals_paper(capsys):
    code, out, _ = run(capsys, "mobility", "--format", "csv")
    assert code == 0
    assert out.splitlines() == (DATA / "paper_table1.csv").read_text().splitlines()
    assert out.splitlines()[0] == "d,1,2,3,4,5,6,7,8"


def test_mobility_formats(capsys):
    _, md, _ = run(capsys, "mobility", "--format", "markdown", "--d", "7", "--g", "1..2")
    assert md.splitlines() == ["| d | 1 | 2 |", "|---|---|---|", "| 7 | 7 | 8 |"]
    _, tex, _ = run(capsys, "mobility", "--format", "latex", "--d", "17", "--g", "8")
    assert r"17 & 94 \\" in tex
    _, js, _ = run(capsys, "mobility", "--format", "json", "--d", "3..4", "--g", "1..2")
    assert json.loads(js) == {"d": [3, 4], "g": [1, 2], "mobility": [[3, 0], [4, 2]]}
    _, text, _ = run(capsys, "mobility")
    assert "94" in text and "-18" in text


def test_leg_dof(capsys):
    legs = "spherical,saddle,universal,hinge,universal,universal,universal"
    code, out, _ = run(capsys, "mobility", "--leg", legs, "--format", "json")
    assert code == 0 and json.loads(out)["dof"] == 14
    _, out, _ = run(capsys, "mobility", "--leg", legs, "--contact", "--format", "json")
    assert json.loads(out)["dof"] == 17
    _, out, _ = run(capsys, "mobility", "--leg", "universal,revolute,revolute", "--contact")
    assert "leg DOF (contact, Kutzbach): 7" in out


def test_bad_input_exit_codes(capsys):
    code, _, err = run(capsys, "mobility", "--leg", "spherical,wobbly")
    assert code == 2 and "unknown joint type 'wobbly'" in err
    code, _, err = run(capsys, "mobility", "--g", "0..9")
    assert code == 2 and "0..8, got 9" in err
    with pytest.raises(SystemExit):
        main(["mobility", "--d", "9..3"])


def test_console_script_version():
    out = subprocess.run([sys.executable, "-m", "spidersym", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"spidersym {__version__}"


def test_csv_is_parseable(capsys):
    _, out, _ = run(capsys, "mobility", "--format", "csv", "--d", "5..6")
    rows = list(csv.reader(io.StringIO(out)))
    assert rows == [["d", "1", "2", "3", "4", "5", "6", "7", "8"], ["5", "5", "4", "3", "2", "1", "0", "-1", "-2"], ["6"] + ["6"] * 8]
