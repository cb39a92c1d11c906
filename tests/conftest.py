"""Shared test helpers: paths to the repo, the shared interop files, and running the engine CLI."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
INTEROP = SHARED / "interop"
SAMPLES = REPO / "sample_scenes"


def run_engine(*args, cwd=None, timeout=120):
    """Run ``python -m fdl_addon.engine ARGS`` and return the CompletedProcess."""
    return subprocess.run([sys.executable, "-m", "fdl_addon.engine", *map(str, args)], cwd=cwd or REPO,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def write_file(tmp_path):
    """Write a text file into tmp_path and return its path."""
    def write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path
    return write
