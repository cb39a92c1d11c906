"""The Blender layer of fdl_addon: rigs, calibration, the FAP shape-key generator, baking, ``.fap``
import/export and the jobs behind the command line and the operators.

Only this package imports ``bpy`` (it cannot be imported without Blender or the ``bpy`` module).
Registration happens here and nowhere else: :data:`MODULES` names the submodules that register
Blender classes, in order; :func:`register` walks it forwards and :func:`unregister` backwards.
"""

from __future__ import annotations

import importlib

import bpy  # noqa: F401  (fails early and clearly outside Blender)

#: Submodules with ``register()``/``unregister()``, in registration order (properties before the
#: operators that use them, operators before the panels that draw them, a parent panel before its
#: sub-panels).
MODULES: list[str] = ["props", "head_items", "ops_scene", "ops_setup", "ops_heads", "ops_storyboard",
                      "ops_pursuit", "fp_overlay", "panels", "fp_picture", "storyboard_ui", "fapmap_list",
                      "cli_command"]

_loaded: list = []


def register() -> None:
    for name in MODULES:
        module = importlib.import_module(f"{__name__}.{name}")
        module.register()
        _loaded.append(module)


def unregister() -> None:
    for module in reversed(_loaded):
        module.unregister()
    _loaded.clear()
