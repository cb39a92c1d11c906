"""The bake job shared by the command line and the operators: FDL scene or ``.fap`` file -> stream
-> bake onto a rig -> save.

:func:`load_stream` turns an input file into a FAP stream, :func:`bake_file` bakes one onto a rig in
the open file, and :func:`run` is the whole headless job (open the rig's ``.blend``, bake, save the
result atomically). Every failure caused by the input is an ``FDLInputError``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import bpy

from ..engine.atomic import clean_leftovers, temp_path
from ..engine.errors import FDLInputError
from ..engine.fapfile import read_fap
from ..engine.stream import FapStream
from . import bake, rigmap

FDL_SUFFIXES = (".fdl", ".lua")


@dataclass
class BakeRequest:
    """One bake job. ``rig`` is a ``.blend`` to open (``None``: the file already open)."""

    source: Path
    out: Path | None = None
    rig: Path | None = None
    object_name: str | None = None
    fps: float | None = None
    seed: int | None = None
    start_frame: int = 1


def load_stream(source: str | os.PathLike, fps: float | None = None, seed: int | None = None) -> FapStream:
    """The FAP stream of an FDL scene (run by the engine) or of a ``.fap`` file."""
    path = Path(source)
    if not path.is_file():
        raise FDLInputError("input file not found", path)
    if path.suffix.lower() == ".fap":
        stream = read_fap(path)
        return stream.resample(fps) if fps and abs(fps - stream.fps) > 1e-9 else stream
    if path.suffix.lower() in FDL_SUFFIXES:
        from ..engine.scene import run_fdl  # the engine's scene runner (pure Python)

        return run_fdl(path, fps=fps, seed=seed)
    suffix = path.suffix or "no suffix"
    raise FDLInputError(f"expected an FDL scene (.fdl) or a FAP file (.fap), got {suffix!r}", path)


def open_rig(path: str | os.PathLike) -> None:
    path = Path(path)
    if not path.is_file():
        raise FDLInputError("rig file not found", path)
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
    except RuntimeError as exc:
        reason = str(exc).strip().splitlines()[-1]
        raise FDLInputError(f"cannot open as a .blend file: {reason}", path) from None


def bake_file(source, mesh=None, *, object_name: str | None = None, fps=None, seed=None,
              start_frame: int = 1, scene=None) -> bake.BakeReport:
    """Bake an input file onto a rig of the open Blender file (the operators' entry point)."""
    stream = load_stream(source, fps, seed)
    mesh, armature = rigmap.find_rig(mesh, object_name)
    return bake.bake(stream, mesh, armature, scene=scene, start_frame=start_frame)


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


def run(request: BakeRequest) -> bake.BakeReport:
    """The headless job: load the input first (fail fast on bad scripts), then the rig, bake, save."""
    stream = load_stream(request.source, request.fps, request.seed)
    if request.out is not None and not Path(request.out).parent.is_dir():
        raise FDLInputError("output directory does not exist", Path(request.out).parent)
    if request.rig is not None:
        open_rig(request.rig)
    mesh, armature = rigmap.find_rig(None, request.object_name)
    report = bake.bake(stream, mesh, armature, start_frame=request.start_frame)
    if request.out is not None:
        save_blend(request.out)
    return report
