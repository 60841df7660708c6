"""``python -m compare.dataset ...``: the same as ``pkm-xval dataset ...``."""

import sys

from compare.dataset import dataset_main

sys.exit(dataset_main())
