"""``python -m compare.sensitivity ...``: the same as ``pkm-xval sensitivity ...``."""

import contextlib
import sys

from compare.sensitivity.command import sensitivity_main

with contextlib.suppress(BrokenPipeError):
    sys.exit(sensitivity_main())
