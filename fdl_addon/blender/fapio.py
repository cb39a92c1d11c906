"""``.fap`` files in and out of Blender: import any MPEG-4 FAP file onto a rig, export a rig's baked
animation back to a FAP file.

Export reads the baker's own F-curves and inverts the mapping with the head's plan
(:meth:`fdl_addon.retarget.plan.Plan.inverse`: shape-key weights times their calibrated FAP values,
bone quaternions decomposed into face-space yaw/pitch/roll, the jaw's closed form, a key set's
measured FAP motion), so import -> export gives the file's values back within a FAP unit (values the rig had to
clamp excepted).
"""

from __future__ import annotations

import os

import bpy
import numpy as np

from ..engine import faps
from ..engine.fapfile import read_fap, write_fap
from ..engine.stream import FapStream
from ..retarget.plan import Channels
from . import action_api, bake, calibrate, rigmap
from .rigmap import RigError


def import_fap(path: str | os.PathLike, mesh, armature=None, **options) -> bake.BakeReport:
    """Read a ``.fap`` file (any of the dialects the engine reads) and bake it onto the rig."""
    return bake.bake(read_fap(path), mesh, armature, **options)


def _curve_values(bag, data_path: str, index: int, frames: np.ndarray):
    if bag is None:
        return None
    fc = bag.fcurves.find(data_path, index=index)
    return None if fc is None else action_api.sample_fcurve(fc, frames)


def _baked_channels(plan, key_bag, arm_bag, frames) -> Channels:
    """The channel values the baker's F-curves hold (channels without curves are left out)."""
    ch = Channels()
    for name in plan.key_names():
        got = _curve_values(key_bag, plan.key_path(name), 0, frames)
        if got is not None:
            ch.keys[name] = got
    for bone in plan.bone_names():
        for prop, size, table in (("rotation_quaternion", 4, ch.rotations), ("location", 3, ch.locations)):
            got = [_curve_values(arm_bag, plan.bone_path(bone, prop), i, frames) for i in range(size)]
            if all(c is not None for c in got):
                table[bone] = np.stack(got, axis=1)
    return ch


def baked_stream(mesh, armature=None) -> FapStream:
    """The FAP stream the rig's baked animation represents."""
    action = bake.baked_action(mesh)
    if action is None:
        raise RigError(f"rig {mesh.name!r} has no baked FAP animation to export")
    fmap = rigmap.load_map(mesh)
    if armature is None and fmap.armature:
        armature = bpy.data.objects.get(fmap.armature)
    numbers = {int(n) for n in action.get("fdl_faps", [])}
    plan = calibrate.calibrate(mesh, armature, fmap, numbers)
    first, last = (int(x) for x in action.get("fdl_frames", action.frame_range))
    frames = np.arange(first, last + 1, dtype=np.float64)
    key = mesh.data.shape_keys
    key_slot = action_api.find_slot(action, key) if key is not None else None
    key_bag = action_api.channelbag(action, key_slot, create=False) if key_slot else None
    arm_slot = action_api.find_slot(action, armature) if armature is not None else None
    arm_bag = action_api.channelbag(action, arm_slot, create=False) if arm_slot else None
    values, mask = plan.inverse(_baked_channels(plan, key_bag, arm_bag, frames), len(frames))
    baked = np.zeros(faps.NUM_FAPS, bool)
    baked[[n - 1 for n in numbers]] = True
    render = bpy.context.scene.render
    fps = float(action.get("fdl_fps", 0.0)) or render.fps / render.fps_base
    return FapStream(np.where(baked, values, 0.0), mask & baked, fps, str(action.get("fdl_stream", mesh.name)))


def export_fap(mesh, path: str | os.PathLike, armature=None) -> FapStream:
    """Write the rig's baked animation to ``path`` (atomically); returns the stream written."""
    stream = baked_stream(mesh, armature)
    write_fap(stream, path)
    return stream
