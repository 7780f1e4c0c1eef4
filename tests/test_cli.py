"""CLI: tables, JSON, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from pivotgait.cli import main


def test_plan_json_stdout(capsys):
    assert main(["plan", "1", "-1", "0", "--turn", "cw", "--json", "-"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["goal"] == [1.0, -1.0, 0.0] and d["robot"] == "hrp2"


def test_negative_start(capsys, tmp_path):
    out = tmp_path / "p.json"
    assert main(["plan", "0.5", "0.5", "0", "--start", "-0.5", "0", "-1.2", "0.19", "0.19", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["start"][2] == -1.2


@pytest.mark.parametrize(
    ("argv", "code", "needle"),
    [
        (["plan", "1", "abc", "0"], 2, "'abc' is not a number"),
        (["plan", "1", "nan", "0"], 2, "not finite"),
        (["plan", "1", "1"], 2, "required"),
        (["plan", "1", "1", "0", "--k-max", "0"], 2, ">= 1"),
        (["plan", "30", "0", "0"], 2, "max_distance"),
        (["plan", "1", "1", "0", "--robot", "nope.toml"], 2, "cannot read"),
        (["plan", "3", "0", "0", "--k-max", "2"], 1, "infeasible"),
        (["plan", "1", "1", "0", "--start", "0", "0", "0", "0.5", "0.19"], 2, "l1"),
    ],
)
def test_exit_codes_and_one_line_errors(argv, code, needle, capsys):
    assert main(argv) == code
    err = capsys.readouterr().err
    assert needle in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "pivotgait", "plan", "1", "1", "0", "--json", "-"], capture_output=True, text=True, check=False)
    assert r.returncode == 0 and json.loads(r.stdout)["sow"] >= 4
