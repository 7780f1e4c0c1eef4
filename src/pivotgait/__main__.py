"""``python -m pivotgait``: the command line."""

from .cli import entry

entry()
