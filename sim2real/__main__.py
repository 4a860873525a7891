"""``python -m sim2real`` is the ``sim2real`` command."""

from sim2real.cli import entry_point

entry_point()
