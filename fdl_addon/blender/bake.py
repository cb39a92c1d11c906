"""The baker: a FAP stream -> keyframes on a rig's shape keys (the Key datablock) and bones.

Values are turned into shape-key weights and bone rotations by the head's retargeting plan
(:meth:`fdl_addon.retarget.plan.Plan.forward`, measured by :mod:`.calibrate`), then
written one F-curve at a time with ``keyframe_points.add`` + ``foreach_set`` through
:mod:`.action_api`. Everything that can fail (map, feature points, FAPU, missing keys or bones) is
checked before the first write, so bad input leaves the scene as it was.

The baker writes an action of its own, ``FDL <mesh>``, with one slot for the Key datablock
(id type 'KEY') and one for the armature object; other animation on the rig is left alone and baking
again replaces only the curves written before. Scene frame rate and frame range follow the stream.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from ..engine import faps
from ..engine.stream import FapStream
from ..retarget.plan import LIP_PAIRS
from . import action_api, calibrate, rigmap
from .rigmap import RigError

#: Custom property on the mesh naming the action its last bake wrote.
ACTION_PROP = "fdl_action"


@dataclass
class BakeReport:
    action: str
    frame_start: int
    frame_end: int
    fps: float
    curves: int
    keyframes: int
    baked: list[int]
    unmapped: list[int]
    clamped: dict[int, tuple[int, float, float]]
    placement: str = "active"

    @property
    def warnings(self) -> list[str]:
        """Readable warnings, each FAP listed once (never per frame)."""
        out = []
        if self.unmapped:
            names = ", ".join(f"{n} {faps.fap(n).name}" for n in self.unmapped)
            out.append(f"the rig does not map FAP(s) {names}: they are not baked")
        for n, (count, lo, hi) in sorted(self.clamped.items()):
            out.append(f"FAP {n} {faps.fap(n).name}: {count} frame(s) beyond the rig's range "
                       f"[{lo:.0f}, {hi:.0f}] were clamped")
        if self.placement == "nla":
            out.append(f"another action is active on the rig; the bake plays from the NLA track "
                       f"{action_api.NLA_TRACK!r} beneath it")
        return out


def used_faps(stream: FapStream) -> set[int]:
    """Low-level FAPs the stream sets in some frame (masked or non-zero)."""
    used = np.flatnonzero(stream.mask.any(axis=0) | (stream.values != 0).any(axis=0)) + 1
    return {int(n) for n in used}


def pair_lips(stream: FapStream) -> FapStream:
    """Copy each inner-lip FAP to its outer-lip partner (and back) where only one of them is set."""
    used = used_faps(stream)
    out = stream
    for inner, outer in LIP_PAIRS.items():
        src, dst = (inner, outer) if inner in used and outer not in used else \
            (outer, inner) if outer in used and inner not in used and inner not in (12, 13) else (0, 0)
        if src:
            if out is stream:
                out = stream.copy()
            out.values[:, dst - 1] = out.values[:, src - 1]
            out.mask[:, dst - 1] = out.mask[:, src - 1]
    return out


def action_name_for(mesh) -> str:
    return f"FDL {mesh.name}"


def set_scene_timing(scene, fps: float, start: int, n_frames: int) -> None:
    """Scene frame rate (integer fps with fps_base for rates like 29.97) and frame range."""
    whole = max(1, int(round(fps)))
    scene.render.fps = whole
    scene.render.fps_base = whole / fps
    scene.frame_start = start
    scene.frame_end = start + max(n_frames, 1) - 1


def bake(stream: FapStream, mesh, armature=None, *, scene=None, start_frame: int = 1,
         action_name: str | None = None, lips_pairing: bool = True) -> BakeReport:
    """Bake ``stream`` onto the rig ``mesh`` (and its ``armature``); returns what was done."""
    action_api.check_version()
    if stream.n_frames == 0:
        raise RigError(f"stream {stream.name!r} has no frames to bake")
    scene = scene or bpy.context.scene
    fmap = rigmap.load_map(mesh)
    if armature is None and fmap.armature:
        armature = bpy.data.objects.get(fmap.armature)
    if lips_pairing:
        stream = pair_lips(stream)
    used = used_faps(stream)
    plan = calibrate.calibrate(mesh, armature, fmap, used)     # raises before anything changes
    mapped = used & plan.faps
    channels = plan.forward(stream.values, mapped)
    frames = start_frame + np.arange(stream.n_frames, dtype=np.float64)

    previous = baked_action(mesh)
    action = previous if previous is not None and action_name is None else \
        action_api.ensure_action(action_name or action_name_for(mesh))
    curves = 0
    placement = "active"
    key = mesh.data.shape_keys
    if key is not None:
        slot, count = _write_curves(action, key, frames, (
            (plan.key_path(name), 0, values, "FAP shape keys")
            for name, values in channels.keys.items()))
        curves += count
        for name in fmap.key_names() - set(channels.keys):
            if name in key.key_blocks:
                key.key_blocks[name].value = 0.0
        placement = action_api.assign(key, action, slot)
    if armature is not None:
        for bone in channels.rotations:
            armature.pose.bones[bone].rotation_mode = "QUATERNION"
        slot, count = _write_curves(action, armature, frames, (
            (plan.bone_path(bone, prop), i, values[:, i], bone)
            for prop, table in (("rotation_quaternion", channels.rotations), ("location", channels.locations))
            for bone, values in table.items() for i in range(values.shape[1])))
        curves += count
        for bone in fmap.bone_names():
            pb = armature.pose.bones.get(bone)
            if pb is not None:
                if bone not in channels.rotations:
                    pb.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
                if bone not in channels.locations:
                    pb.location = (0.0, 0.0, 0.0)
        if action_api.assign(armature, action, slot) == "nla":
            placement = "nla"
    action["fdl_faps"] = sorted(mapped)
    action["fdl_stream"] = stream.name
    action["fdl_fps"] = float(stream.fps)
    action["fdl_frames"] = [int(start_frame), int(start_frame + stream.n_frames - 1)]
    mesh[ACTION_PROP] = action.name
    rigmap.store_map(mesh, fmap)
    set_scene_timing(scene, stream.fps, start_frame, stream.n_frames)
    unmapped = sorted((used - mapped - {1, 2}) | used_high_level(stream) | (used & {1, 2}))
    return BakeReport(action.name, start_frame, start_frame + stream.n_frames - 1, stream.fps, curves,
                      curves * stream.n_frames, sorted(mapped), unmapped, channels.clamped, placement)


def _write_curves(action, owner, frames, curves) -> tuple:
    """Replace what the baker wrote before in ``owner``'s slot with ``curves`` (data path, index,
    values, group); returns the slot and how many F-curves were written."""
    slot = action_api.ensure_slot(action, owner)
    action_api.remove_written(action, slot)
    bag = action_api.channelbag(action, slot)
    written = []
    for path, index, values, group in curves:
        action_api.write_fcurve(bag, path, index, frames, values, group)
        written.append((path, index))
    action_api.record_written(action, slot, written)
    return slot, len(written)


def used_high_level(stream: FapStream) -> set[int]:
    """FAP 1 / FAP 2 when the stream carries viseme or expression fields (not rendered here)."""
    out = set()
    if np.any(stream.viseme != 0):
        out.add(1)
    if np.any(stream.expression != 0):
        out.add(2)
    return out


def baked_action(mesh):
    """The baker's action for the rig ``mesh``, or ``None`` when it has not been baked."""
    for name in (mesh.get(ACTION_PROP), action_name_for(mesh)):
        action = bpy.data.actions.get(name) if name else None
        if action_api.is_owned(action):
            return action
    return None


def clear(mesh, armature=None) -> bool:
    """Remove the baked animation from the rig and reset its FAP keys and bones to rest."""
    action = baked_action(mesh)
    if action is None:
        return False
    fmap = rigmap.load_map(mesh)
    if armature is None and fmap.armature:
        armature = bpy.data.objects.get(fmap.armature)
    for id_block in (mesh.data.shape_keys, armature):
        if id_block is not None:
            action_api.unassign(id_block, action)
    key = mesh.data.shape_keys
    for name in fmap.key_names():
        if key is not None and name in key.key_blocks:
            key.key_blocks[name].value = 0.0
    for bone in fmap.bone_names():
        pb = armature.pose.bones.get(bone) if armature is not None else None
        if pb is not None:
            pb.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
            pb.location = (0.0, 0.0, 0.0)
    bpy.data.actions.remove(action)
    if ACTION_PROP in mesh:
        del mesh[ACTION_PROP]
    return True
