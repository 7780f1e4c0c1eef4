"""The README's Python example prints what the README says it prints (docs must not drift)."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks() -> tuple[str, str]:
    text = README.read_text()
    section = text[text.index("## Python") :]
    code = re.search(r"```python\n(.*?)```", section, re.S)
    out = re.search(r"prints\n\n```\n(.*?)```", section, re.S)
    assert code and out, "README: the Python example and its output block"
    return code.group(1), out.group(1)


def test_readme_python_example_output() -> None:
    code, expected = _blocks()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(code, "README.md", "exec"), {})
    assert buf.getvalue().strip().splitlines() == expected.strip().splitlines()
