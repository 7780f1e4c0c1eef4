"""The paper's numerical study (Sec. IV-V) as ``pivotgait demo``.

* :mod:`.experiment`: the planned cases (Fig. 11 targets A, B, C; Sec. V targets)
  and their energies under both energy models;
* :mod:`.fig11`: Fig. 11 and the Sec. V figure;
* :mod:`.fig12`: the null-space optimisation of Fig. 12 and the random-goal check;
* :mod:`.walk_energy`: the whole-walk LIPM energy with double supports;
* :mod:`.tables`: the table of every plan (Markdown, CSV);
* :mod:`.report`: ``report.md``;
* :mod:`.demo`: :func:`~pivotgait.study.demo.run_demo`, which runs it all.
"""

from __future__ import annotations

__all__ = ["run_demo"]


def run_demo(*args: object, **kwargs: object) -> dict[str, object]:
    """Run the study; see :func:`pivotgait.study.demo.run_demo`."""
    from .demo import run_demo as _run

    return _run(*args, **kwargs)  # type: ignore[arg-type]
