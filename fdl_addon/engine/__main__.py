"""``python -m fdl_addon.engine``: see :mod:`fdl_addon.engine.cli`."""

import sys

from .cli import main

sys.exit(main())
