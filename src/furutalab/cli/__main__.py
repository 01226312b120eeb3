"""``python -m furutalab.cli``."""

from furutalab.cli import entry

entry()
