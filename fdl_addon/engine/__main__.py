"""``python -m fdl_addon.engine``: see :mod:`fdl_addon.engine.cli`."""

import os
import sys

# Before numpy loads: a command's numpy work is small arrays, for which starting a BLAS thread pool
# costs more (tens of ms on a short ``align``) than it gives; batch workers inherit it, one per core.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from .cli import main  # noqa: E402

sys.exit(main())
