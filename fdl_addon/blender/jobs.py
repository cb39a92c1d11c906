"""The files of a headless job: opening the rig's ``.blend`` and saving the result atomically.

The job itself (input -> stream -> bake -> save/render) is :func:`.headless.run_job`, on the same
:mod:`.pipeline` as the operators. Every failure caused by the input is an ``FDLInputError``.
"""

from __future__ import annotations

import os
from pathlib import Path

import bpy

from ..engine.atomic import clean_leftovers, temp_path
from ..engine.errors import FDLInputError


def open_rig(path: str | os.PathLike) -> None:
    path = Path(path)
    if not path.is_file():
        raise FDLInputError("rig file not found", path)
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
    except RuntimeError as exc:
        reason = str(exc).strip().splitlines()[-1]
        raise FDLInputError(f"cannot open as a .blend file: {reason}", path) from None


def save_blend(path: str | os.PathLike) -> None:
    """Save the open file as ``path`` without ever leaving a half-written file there."""
    path = Path(path)
    if not path.parent.is_dir():
        raise FDLInputError("output directory does not exist", path.parent)
    clean_leftovers(path)                        # what a killed bake left behind
    tmp = temp_path(path, ".blend")
    tmp.unlink()                                 # Blender would keep an existing file as ".blend1"
    try:
        bpy.ops.wm.save_as_mainfile(filepath=str(tmp), copy=True, compress=True)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
