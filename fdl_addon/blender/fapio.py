"""``.fap`` files in and out of Blender: import any MPEG-4 FAP file onto a rig, export a rig's baked
animation back to a FAP file.

Import plays the whole file: frames that set FAP 1 (viseme) or FAP 2 (expression) get those rendered
through the engine's viseme and expression tables (:func:`render_high_level`) wherever the file does
not set the low-level FAPs themselves. Like a bake, import keeps the scene's frame rate unless asked
to fit the scene.

Export reads the baker's own F-curves and inverts the mapping exactly (shape-key weights times their
calibrated FAP values, bone quaternions decomposed into face-space yaw/pitch/roll, the jaw's closed
form), so import -> export gives the file's values back within a FAP unit (values the rig had to
clamp excepted).
"""

from __future__ import annotations

import json
import os

import bpy
import numpy as np

from ..engine import faps
from ..engine.fapfile import read_fap, write_fap
from ..engine.stream import FapStream
from . import action_api, bake, calibrate, quat, rigmap
from .calibrate import ChainPlan
from .rigmap import RigError

#: FAP 2's expression numbers (MPEG-4: 1 joy ... 6 surprise) -> names in the expression database.
EXPRESSION_NAMES = {1: "joy", 2: "sadness", 3: "anger", 4: "fear", 5: "disgust", 6: "surprise"}
#: Largest viseme_blend / expression_intensity value (6-bit fields).
HIGH_LEVEL_MAX = 63.0


def render_high_level(stream: FapStream) -> FapStream:
    """FAP 1 and FAP 2 turned into low-level FAPs where the stream sets them and leaves those FAPs
    unset: viseme1 * blend/63 + viseme2 * (1 - blend/63), and the sum of each selected expression
    times its intensity/63. The rendered fields and their mask bits are cleared (the low-level FAPs
    now carry them)."""
    vis_frames = np.flatnonzero(stream.viseme.any(axis=1))
    exp_frames = np.flatnonzero(stream.expression.any(axis=1))
    if not len(vis_frames) and not len(exp_frames):
        return stream
    from ..engine.expressions import ExpressionDatabase
    from ..engine.visemes import viseme_table

    out = stream.copy()
    added = np.zeros_like(out.values)
    if len(vis_frames):
        table = viseme_table()
        v = stream.viseme[vis_frames]
        first, second = np.clip(v[:, 0], 0, len(table) - 1), np.clip(v[:, 1], 0, len(table) - 1)
        blend = np.clip(v[:, 2], 0, HIGH_LEVEL_MAX)[:, None] / HIGH_LEVEL_MAX
        added[vis_frames] += table[first] * blend + table[second] * (1.0 - blend)
        out.viseme[vis_frames] = 0
        out.mask[vis_frames, 0] = False
    if len(exp_frames):
        database = ExpressionDatabase.load()
        poses = np.zeros((7, faps.NUM_FAPS))
        for number, name in EXPRESSION_NAMES.items():
            poses[number] = database.vector(name)
        e = stream.expression[exp_frames]
        for select, intensity in ((0, 1), (2, 3)):
            chosen = np.clip(e[:, select], 0, 6)
            added[exp_frames] += poses[chosen] * (np.clip(e[:, intensity], 0, HIGH_LEVEL_MAX) / HIGH_LEVEL_MAX)[:, None]
        out.expression[exp_frames] = 0
        out.mask[exp_frames, 1] = False
    free = ~stream.mask & (added != 0)
    free[:, :2] = False
    out.values[free] = added[free]
    out.mask |= free
    return out


def read_for_bake(path: str | os.PathLike) -> FapStream:
    """A ``.fap`` file (any dialect the engine reads) as the stream a bake plays."""
    return render_high_level(read_fap(path))


def import_fap(path: str | os.PathLike, mesh, armature=None, **options) -> bake.BakeReport:
    """Read a ``.fap`` file and bake it onto the rig (``options`` as :func:`.bake.bake` takes)."""
    return bake.bake(read_for_bake(path), mesh, armature, **options)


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
    modes = json.loads(action.get("fdl_rotation_modes", "{}"))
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
                got = _bone_value(arm_bag, plan, frames, bone_cache, modes)
                if got is not None and not found:
                    total, found = got, True
                    break
        if found:
            values[:, number - 1] = total
            mask[:, number - 1] = True
    render = bpy.context.scene.render
    fps = float(action.get("fdl_fps", 0.0)) or render.fps / render.fps_base
    return FapStream(values, mask, fps, str(action.get("fdl_stream", mesh.name)))


def _bone_value(bag, plan, frames, cache, modes):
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
        mode = modes.get(plan.bone, "QUATERNION")
        prop, width = bake.ROTATION_PATHS.get(mode, ("rotation_euler", 3))
        values = [_curve_values(bag, f"{path}.{prop}", i, frames) for i in range(width)]
        cache[(plan.bone, "rot")] = None if any(c is None for c in values) else \
            quat.decompose(bake.quaternions_from(np.stack(values, axis=1), mode), plan.to_bone)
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
