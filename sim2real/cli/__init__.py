"""The ``sim2real`` command line (argparse): parsing and printing only, the work is library code.

One module per command family (``anneal``, ``evaluate``, ``demo``, ``bench``, ``play``,
``importers``, ...), shared options in ``options``, the parser and the exit statuses in ``main``.
"""

from sim2real.cli.main import build_parser, entry_point, main

__all__ = ["build_parser", "entry_point", "main"]
