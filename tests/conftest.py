"""Fixtures shared by the top-level tests."""

from pathlib import Path

import pytest


@pytest.fixture
def write_file(tmp_path):
    """Write a text file into tmp_path and return its path."""
    def write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path
    return write
