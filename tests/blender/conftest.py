"""pytest setup for the Blender-layer tests: they need the real ``bpy`` module."""


import bpy  # noqa: F401,E402  (these tests need the real bpy module)
import pytest

import fdl_addon.blender as addon


@pytest.fixture
def registered():
    """The add-on registered for the test (its operators, panels and properties)."""
    addon.register()
    yield
    addon.unregister()
