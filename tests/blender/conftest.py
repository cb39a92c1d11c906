"""pytest setup for the Blender-layer tests: they need the real ``bpy`` module."""


import bpy  # noqa: F401,E402  (these tests need the real bpy module)
