"""Fuzz harness (hypothesis) of the CLI arguments, robot-profile TOML and goals CSV parsing.

Every generated input goes through ``pivotgait.cli.main(argv)`` in this process
(and TOML texts also through ``pivotgait.load_robot``). An input is a *finding*
when ``main`` raises, returns an exit code outside {0, 1, 2}, or prints a
traceback; ``load_robot`` must return a Robot or raise ProfileError.

Run by hand, for a time budget, printing the counts::

    .venv/bin/python tests/fuzz/fuzz_cli.py --minutes 10

The normal test run calls :func:`run` for a few examples (tests/test_fuzz_smoke.py
is not needed: tests/test_reliability.py imports this file).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pivotgait import HRP2, ProfileError, Robot, load_robot
from pivotgait.cli import main

WORK = Path(tempfile.mkdtemp(prefix="pivotgait-fuzz-"))

FINDINGS: list[dict[str, Any]] = []
COUNTS: Counter[str] = Counter()

# ------------------------------------------------------------------------------------
# strategies

_special = st.sampled_from(
    ["nan", "NaN", "inf", "-inf", "+inf", "1e309", "-0", "0x10", "1_000", "", " ", "--", "-",
     "1e-400", "١", "½", "3.", ".5", "-.5", "1e", "e1", "None", "True", "0.19", "-1.2"]
)
_num = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-3, 3).map(lambda v: f"{v:.3f}"),
    st.integers(-10**6, 10**6).map(str),
    _special,
)
_text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)
_token = st.one_of(_num, _text, st.sampled_from(
    ["--start", "--robot", "--method", "--no-energy", "--turn", "--final-stance", "--k-max",
     "--max-distance", "--json", "--plot", "--out", "--workers", "--scheduler", "--help", "-h",
     "--version", "sqp", "paper", "cw", "ccw", "parallel", "free", "hrp2", "plan", "batch", "walk"]
))

FIELDS = list(HRP2.to_dict())


def _toml_value() -> st.SearchStrategy[str]:
    return st.one_of(
        st.floats(allow_nan=False, allow_infinity=False, width=32).map(lambda v: repr(float(v))),
        st.floats(-1.0, 3.0).map(repr),
        st.integers(-5, 500).map(str),
        st.sampled_from(["nan", "inf", "-inf", "true", "false", '"0.19"', '"hrp2"', "[0.19, 0.27]",
                         "{ a = 1 }", "1979-05-27", '""', "0.19 m", "= 1", "[", "'x'"]),
        _text.map(json.dumps),
    )


@st.composite
def toml_texts(draw: st.DrawFn) -> str:
    """Profiles near the valid one: fields dropped, added, retyped, scaled; or garbage."""
    kind = draw(st.sampled_from(["mutate", "mutate", "mutate", "garbage", "table"]))
    if kind == "garbage":
        return draw(st.text(max_size=200))
    base = {k: (json.dumps(v) if isinstance(v, str) else repr(float(v))) for k, v in HRP2.to_dict().items()}
    for name in draw(st.lists(st.sampled_from(FIELDS), max_size=4)):
        action = draw(st.sampled_from(["drop", "value", "scale"]))
        if action == "drop":
            base.pop(name, None)
        elif action == "value":
            base[name] = draw(_toml_value())
        elif name != "name":
            base[name] = repr(float(getattr(HRP2, name)) * draw(st.sampled_from([-1.0, 0.0, 0.5, 2.0, 180 / math.pi, 1000.0])))
    for extra in draw(st.lists(_text.filter(lambda s: s.isidentifier()), max_size=2)):
        base[extra] = draw(_toml_value())
    body = "\n".join(f"{k} = {v}" for k, v in base.items())
    if kind == "table":
        body = "[robot]\n" + body
    return body + "\n"


@st.composite
def csv_texts(draw: st.DrawFn) -> str:
    header = draw(st.sampled_from(["x,y,theta", "id,x,y,theta", "x,y", "x,y,theta,foo", "", "x,y,theta,start_x"]))
    rows = draw(st.lists(st.lists(_num, min_size=0, max_size=5).map(",".join), max_size=4))
    return "\n".join([header, *rows]) + "\n"


@st.composite
def argvs(draw: st.DrawFn) -> list[str]:
    """A CLI command line: mostly well-formed with a few bad tokens, sometimes pure noise."""
    shape = draw(st.sampled_from(["plan", "plan", "plan", "robot", "batch", "noise", "walk"]))
    if shape == "noise":
        return draw(st.lists(_token, max_size=8))
    if shape == "batch":
        csv_path = WORK / f"g{draw(st.integers(0, 3))}.csv"
        csv_path.write_text(draw(csv_texts()))
        out = WORK / f"o{draw(st.integers(0, 3))}.jsonl"
        if draw(st.booleans()) and out.exists():
            out.unlink()
        argv = ["batch", str(csv_path), "--out", str(out), "--k-max", draw(st.sampled_from(["1", "2"]))]
        argv += draw(st.lists(_token, max_size=2))
        return argv
    goal = [draw(st.one_of(st.floats(-1.5, 1.5).map(lambda v: f"{v:.2f}"), _num)) for _ in range(draw(st.integers(0, 4)))]
    argv = ["walk" if shape == "walk" else "plan", *goal]
    if shape == "walk":
        argv += ["--out", str(WORK / "walk")]
    if shape == "robot":
        p = WORK / "fuzz.toml"
        p.write_text(draw(toml_texts()))
        argv += ["--robot", str(p)]
    # keep planning short: a small k_max most of the time
    if draw(st.integers(0, 9)) < 8:
        argv += ["--k-max", draw(st.sampled_from(["1", "2", "3"]))]
    for _ in range(draw(st.integers(0, 3))):
        opt = draw(st.sampled_from(["--start", "--method", "--no-energy", "--turn", "--final-stance",
                                    "--max-distance", "--json", "--k-max", "--robot", "--bogus"]))
        n = {"--start": draw(st.integers(3, 6)), "--no-energy": 0}.get(opt, 1)
        vals = [draw(_token) for _ in range(n)]
        if opt == "--json":
            vals = [draw(st.sampled_from(["-", str(WORK / "p.json"), str(WORK / "nodir" / "p.json")]))]
        argv += [opt, *vals]
    return argv


# ------------------------------------------------------------------------------------
# one input


def check_argv(argv: list[str]) -> None:
    """Run the CLI on ``argv``; record a finding when it misbehaves."""
    err, out = io.StringIO(), io.StringIO()
    code: Any = None
    exc_text = ""
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(argv)
    except BaseException as exc:  # a finding, whatever it is
        exc_text = f"{type(exc).__name__}: {exc}"
    stderr = err.getvalue()
    COUNTS["cli"] += 1
    COUNTS[f"exit {code}"] += 1
    if exc_text or code not in (0, 1, 2) or "Traceback" in stderr:
        FINDINGS.append({"argv": argv, "exit": code, "raised": exc_text, "stderr": stderr[-600:]})
        COUNTS["findings"] += 1
        return
    # count "\n" lines: str.splitlines() would also split at \v, \f, \x1c.. echoed from argv
    if code != 0 and len([ln for ln in stderr.split("\n") if ln.strip()]) != 1:
        FINDINGS.append({"argv": argv, "exit": code, "stderr": stderr[-600:], "why": "not one stderr line"})
        COUNTS["findings"] += 1


def check_toml(text: str) -> None:
    """``load_robot`` on ``text`` must give a Robot or a ProfileError."""
    p = WORK / "direct.toml"
    p.write_text(text)
    COUNTS["toml"] += 1
    try:
        r = load_robot(p)
        assert isinstance(r, Robot)
        COUNTS["toml ok"] += 1
    except ProfileError as exc:
        COUNTS["toml ProfileError"] += 1
        if not str(exc):
            FINDINGS.append({"toml": text, "raised": "empty ProfileError message"})
    except BaseException as exc:
        FINDINGS.append({"toml": text, "raised": f"{type(exc).__name__}: {exc}"})
        COUNTS["findings"] += 1


_SETTINGS = settings(
    deadline=None, database=None, suppress_health_check=list(HealthCheck), max_examples=100
)


@_SETTINGS
@given(argvs())
def fuzz_cli(argv: list[str]) -> None:
    check_argv(argv)


@_SETTINGS
@given(toml_texts())
def fuzz_toml(text: str) -> None:
    check_toml(text)


def run(seconds: float, *, examples: int = 100) -> dict[str, Any]:
    """Fuzz for ``seconds`` (at least one round of each); return counts and findings."""
    t0 = time.monotonic()
    rounds = 0
    cli = settings(_SETTINGS, max_examples=examples)(fuzz_cli.hypothesis.inner_test)  # type: ignore[attr-defined]
    tom = settings(_SETTINGS, max_examples=examples)(fuzz_toml.hypothesis.inner_test)  # type: ignore[attr-defined]
    cli_g = given(argvs())(cli)
    tom_g = given(toml_texts())(tom)
    while True:
        cli_g()
        tom_g()
        rounds += 1
        if time.monotonic() - t0 >= seconds:
            break
    return {"seconds": round(time.monotonic() - t0, 1), "rounds": rounds, "counts": dict(COUNTS),
            "findings": FINDINGS}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--report", default="-", help="JSON report file ('-' = stdout)")
    a = ap.parse_args()
    os.environ.setdefault("MPLBACKEND", "Agg")
    res = run(a.minutes * 60.0)
    text = json.dumps(res, indent=1, default=str)
    if a.report == "-":
        print(text)
    else:
        Path(a.report).write_text(text)
    sys.exit(1 if res["findings"] else 0)
