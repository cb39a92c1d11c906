"""pytest setup for the Blender-layer tests: they need the real ``bpy`` module."""

import pytest

pytest.importorskip("bpy")
