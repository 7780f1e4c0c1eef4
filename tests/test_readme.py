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


def _shell_commands() -> list[str]:
    section = README.read_text().split("## The two commands", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.*?)\n```", section, re.S)


def test_ci_and_fresh_clone_check_run_the_readme_commands() -> None:
    """`.ci/run` runs the README's test command verbatim; the fresh-clone check finds the demo
    command with its own pattern (so neither drifts from the README)."""
    demo, tests = _shell_commands()
    root = README.parent
    ci_lines = (root / ".ci" / "run").read_text().splitlines()
    assert any(line.strip().startswith('"$PY"') and line.endswith(tests.split("&&", 1)[1]) for line in ci_lines)
    assert tests.startswith("python3 -m venv .venv && ")
    script = (root / "scripts" / "fresh_clone_check.sh").read_text()
    pattern = re.search(r"grep -m1 -E '(.*?)' README\.md", script)
    assert pattern, "scripts/fresh_clone_check.sh: the grep for the demo command"
    found = [line for line in README.read_text().splitlines() if re.search(pattern.group(1), line)]
    assert found[0] == demo
