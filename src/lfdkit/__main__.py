"""``python -m lfdkit`` runs the CLI."""

from lfdkit.cli import _entry

_entry()
