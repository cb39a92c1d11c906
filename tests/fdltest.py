"""Paths and helpers shared by the test modules (import as ``from fdltest import ...``).

A plain module rather than conftest.py: several test folders have a conftest of their own.
"""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("FDL_SHARED", REPO.parent / "shared"))   # reference files beside the repo
INTEROP = SHARED / "interop"
SAMPLES = REPO / "sample_scenes"


def run_engine(*args, cwd=None, timeout=120):
    """Run ``python -m fdl_addon.engine ARGS`` and return the CompletedProcess."""
    return subprocess.run([sys.executable, "-m", "fdl_addon.engine", *map(str, args)], cwd=cwd or REPO,
                          capture_output=True, text=True, timeout=timeout)
