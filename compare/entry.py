"""The ``pkm-xval`` console script: :func:`compare.cli.main`, interruptible from the start.

Why a module of its own: importing the CLI (numpy, the parsers of every command) takes a
few tenths of a second, and a Ctrl-C in that window arrived before :func:`compare.cli.main`
could catch it, as a traceback. Here the import itself is guarded.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pkm-xval`` (see :func:`compare.cli.main`); 130 if interrupted while starting."""
    try:
        from compare.cli import main as cli_main
    except KeyboardInterrupt:
        print("pkm-xval: interrupted", file=sys.stderr)
        return 130
    return cli_main(argv)
