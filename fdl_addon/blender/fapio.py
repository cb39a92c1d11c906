"""``.fap`` files in and out of Blender: import any MPEG-4 FAP file onto a rig, export a rig's baked
animation back to a FAP file.

Export reads the baker's own F-curves and inverts the mapping exactly (shape-key weights times their
calibrated FAP values, bone quaternions decomposed into face-space yaw/pitch/roll, the jaw's closed
form), so import -> export gives the file's values back within a FAP unit (values the rig had to
clamp excepted).
"""

from __future__ import annotations

import os

import bpy
import numpy as np

from ..engine import faps
from ..engine.fapfile import read_fap, write_fap
from ..engine.stream import FapStream
from . import action_api, bake, calibrate, quat, rigmap
from .calibrate import ChainPlan
from .rigmap import RigError


def import_fap(path: str | os.PathLike, mesh, armature=None, **options) -> bake.BakeReport:
    """Read a ``.fap`` file (any of the dialects the engine reads) and bake it onto the rig."""
    return bake.bake(read_fap(path), mesh, armature, **options)


def _curve_values(bag, data_path: str, index: int, frames: np.ndarray):
    if bag is None:
        return None
    fc = bag.fcurves.find(data_path, index=index)
    return None if fc is None else action_api.sample_fcurve(fc, frames)


def baked_stream(mesh, armature=None) -> FapStream:
    """The FAP stream the rig's baked animation represents."""
    action = bake.baked_action(mesh)
    if action is None:
        raise RigError(f"rig {mesh.name!r} has no baked FAP animation to export")
    fmap = rigmap.load_map(mesh)
    if armature is None and fmap.armature:
        armature = bpy.data.objects.get(fmap.armature)
    numbers = [int(n) for n in action.get("fdl_faps", [])]
    cal = calibrate.calibrate(mesh, armature, fmap, set(numbers))
    first, last = (int(x) for x in action.get("fdl_frames", action.frame_range))
    frames = np.arange(first, last + 1, dtype=np.float64)
    n = len(frames)
    key = mesh.data.shape_keys
    key_slot = action_api.find_slot(action, key) if key is not None else None
    key_bag = action_api.channelbag(action, key_slot, create=False) if key_slot else None
    arm_slot = action_api.find_slot(action, armature) if armature is not None else None
    arm_bag = action_api.channelbag(action, arm_slot, create=False) if arm_slot else None

    values = np.zeros((n, faps.NUM_FAPS))
    mask = np.zeros((n, faps.NUM_FAPS), bool)
    bone_cache: dict[str, tuple] = {}
    for number in numbers:
        total, found = np.zeros(n), False
        for plan in cal.plans.get(number, []):
            if isinstance(plan, ChainPlan):
                weights = [_curve_values(key_bag, f'key_blocks["{bpy.utils.escape_identifier(k)}"].value', 0,
                                         frames) for k in plan.names]
                if any(w is None for w in weights):
                    continue
                magnitude = sum(w * a for w, a in zip(weights, plan.at, strict=True))
                total += -magnitude if plan.side == "neg" else magnitude
                found = True
            else:
                got = _bone_value(arm_bag, plan, frames, bone_cache)
                if got is not None and not found:
                    total, found = got, True
                    break
        if found:
            values[:, number - 1] = total
            mask[:, number - 1] = True
    render = bpy.context.scene.render
    fps = float(action.get("fdl_fps", 0.0)) or render.fps / render.fps_base
    return FapStream(values, mask, fps, str(action.get("fdl_stream", mesh.name)))


def _bone_value(bag, plan, frames, cache):
    path = f'pose.bones["{bpy.utils.escape_identifier(plan.bone)}"]'
    if plan.mode == "location":
        if (plan.bone, "loc") not in cache:
            loc = [_curve_values(bag, path + ".location", i, frames) for i in range(3)]
            cache[(plan.bone, "loc")] = None if any(c is None for c in loc) else np.stack(loc, axis=1)
        loc = cache[(plan.bone, "loc")]
        if loc is None:
            return None
        shift = np.linalg.solve(plan.to_bone, loc.T).T          # back to face coordinates
        return shift @ plan.axis_face / plan.unit
    if (plan.bone, "rot") not in cache:
        q = [_curve_values(bag, path + ".rotation_quaternion", i, frames) for i in range(4)]
        cache[(plan.bone, "rot")] = None if any(c is None for c in q) else \
            quat.decompose(np.stack(q, axis=1), plan.to_bone)
    angles = cache[(plan.bone, "rot")]
    if angles is None:
        return None
    axis = next(k for k, v in calibrate.AXES.items() if np.allclose(v, plan.axis_face))
    if plan.jaw is None:
        return angles[axis] / plan.unit
    return calibrate.displacement_for(angles[axis], plan.jaw) / plan.unit


def export_fap(mesh, path: str | os.PathLike, armature=None) -> FapStream:
    """Write the rig's baked animation to ``path`` (atomically); returns the stream written."""
    stream = baked_stream(mesh, armature)
    write_fap(stream, path)
    return stream
