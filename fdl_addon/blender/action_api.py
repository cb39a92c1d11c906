"""Every contact with Blender's animation data model: actions, slots, channelbags, F-curves, NLA.

This is the one module that knows how the supported Blender versions (4.5 LTS to 5.3) differ; the
rest of the add-on calls the functions below. Channelbags are found and made with Blender's own
``bpy_extras.anim_utils`` helpers (5.0 added ``action_ensure_channelbag_for_slot``; on 4.5 the
keyframe strip makes it), and 5.x takes an F-curve's group in ``fcurves.new`` (4.5 sets it after).

The baker owns its actions: they carry the custom property ``fdl_bake`` and remember which F-curves
they wrote, so baking again replaces exactly those and leaves everything else alone.
"""

from __future__ import annotations

import json

import bpy
import numpy as np
from bpy_extras import anim_utils

from ..engine.errors import FDLInputError

#: Custom property marking an action written by the baker.
OWNER_PROP = "fdl_bake"
#: Custom property (JSON) listing the data paths written per slot identifier.
WRITTEN_PROP = "fdl_written"
#: Name of the NLA track used when another action already occupies the active slot.
NLA_TRACK = "FDL bake"


#: The oldest Blender the add-on runs on (4.5 LTS); keep in step with ``blender_manifest.toml``.
MIN_VERSION = (4, 5, 0)


def check_version() -> None:
    """Refuse to run on a Blender older than :data:`MIN_VERSION`."""
    if bpy.app.version < MIN_VERSION:
        raise FDLInputError(f"Blender {bpy.app.version_string} is too old: fdl_addon needs "
                            f"{'.'.join(map(str, MIN_VERSION[:2]))} or later")


def id_type_of(id_block) -> str:
    """The slot id type for a datablock: 'KEY' for shape keys, 'OBJECT' for objects."""
    if isinstance(id_block, bpy.types.Key):
        return "KEY"
    if isinstance(id_block, bpy.types.Object):
        return "OBJECT"
    raise TypeError(f"cannot animate {type(id_block).__name__}")


def is_owned(action) -> bool:
    return action is not None and bool(action.get(OWNER_PROP, False))


def ensure_action(name: str):
    """The baker's action called ``name``, created when missing. A foreign action that happens to
    have this name is never reused: ours gets a suffixed name instead."""
    action = bpy.data.actions.get(name)
    if action is not None and is_owned(action):
        return action
    action = bpy.data.actions.new(name)
    action[OWNER_PROP] = True
    action.use_fake_user = False
    return action


def ensure_slot(action, id_block):
    """The slot of ``action`` meant for ``id_block`` (matched by id type and name)."""
    id_type = id_type_of(id_block)
    for slot in action.slots:
        if slot.target_id_type == id_type and slot.name_display == id_block.name:
            return slot
    return action.slots.new(id_type=id_type, name=id_block.name)


def find_slot(action, id_block):
    id_type = id_type_of(id_block)
    for slot in action.slots:
        if slot.target_id_type == id_type and slot.name_display == id_block.name:
            return slot
    return None


def channelbag(action, slot, create: bool = True):
    """The channelbag holding ``slot``'s F-curves (``None`` when absent and not created)."""
    if not create:
        return anim_utils.action_get_channelbag_for_slot(action, slot)
    ensure = getattr(anim_utils, "action_ensure_channelbag_for_slot", None)
    if ensure is not None:
        return ensure(action, slot)
    layer = action.layers[0] if action.layers else action.layers.new("FDL")
    strip = layer.strips[0] if layer.strips else layer.strips.new(type="KEYFRAME")
    return strip.channelbag(slot, ensure=True)


def _written(action) -> dict:
    try:
        return json.loads(action.get(WRITTEN_PROP, "{}"))
    except (TypeError, ValueError):
        return {}


def remove_written(action, slot) -> int:
    """Remove the F-curves the baker wrote earlier into ``slot``; returns how many went."""
    bag = channelbag(action, slot, create=False)
    record = _written(action)
    paths = {tuple(p) for p in record.pop(slot.identifier, [])}
    removed = 0
    if bag is not None and paths:
        for fc in list(bag.fcurves):
            if (fc.data_path, fc.array_index) in paths:
                bag.fcurves.remove(fc)
                removed += 1
    action[WRITTEN_PROP] = json.dumps(record)
    return removed


def record_written(action, slot, paths) -> None:
    record = _written(action)
    record[slot.identifier] = sorted([list(p) for p in paths])
    action[WRITTEN_PROP] = json.dumps(record)


def _new_fcurve(bag, data_path: str, index: int, group: str):
    """A new F-curve in ``group``: 5.x takes ``group_name`` directly, 4.5 needs the group set."""
    try:
        return bag.fcurves.new(data_path, index=index, group_name=group)
    except TypeError:
        fc = bag.fcurves.new(data_path, index=index)
        if group and hasattr(bag, "groups"):
            fc.group = bag.groups.get(group) or bag.groups.new(group)
        return fc


def write_fcurve(bag, data_path: str, index: int, frames: np.ndarray, values: np.ndarray,
                 group: str | None = None):
    """One F-curve with a key per frame, written in bulk (``keyframe_points.add`` + ``foreach_set``).

    An existing curve with the same path and index is replaced. Keys keep Blender's default
    Bezier/auto-clamped interpolation, which passes through every sample exactly.
    """
    old = bag.fcurves.find(data_path, index=index)
    if old is not None:
        bag.fcurves.remove(old)
    fc = _new_fcurve(bag, data_path, index, group or "")
    n = len(frames)
    fc.keyframe_points.add(n)
    co = np.empty((n, 2), dtype=np.float32)
    co[:, 0] = frames
    co[:, 1] = values
    fc.keyframe_points.foreach_set("co", co.ravel())
    fc.update()
    return fc


def read_fcurve(fc) -> tuple[np.ndarray, np.ndarray]:
    """Key frames and values of an F-curve as float64 arrays."""
    n = len(fc.keyframe_points)
    co = np.empty(2 * n, dtype=np.float32)
    fc.keyframe_points.foreach_get("co", co)
    co = co.reshape(n, 2).astype(np.float64)
    return co[:, 0], co[:, 1]


def sample_fcurve(fc, frames: np.ndarray) -> np.ndarray:
    """The curve's values at ``frames``: straight from the keys when there is one key per frame
    (what the baker writes), otherwise by evaluating the curve."""
    kf, kv = read_fcurve(fc)
    if len(kf) == len(frames) and np.allclose(kf, frames):
        return kv
    return np.array([fc.evaluate(float(f)) for f in frames])


def assign(id_block, action, slot) -> str:
    """Make ``id_block`` play ``slot`` of ``action``. When the datablock already plays an action of
    someone else, that stays active and ours goes to an NLA track beneath it.
    Returns 'active' or 'nla'."""
    ad = id_block.animation_data or id_block.animation_data_create()
    if ad.action is None or ad.action == action or is_owned(ad.action):
        if ad.action != action:
            ad.action = action
        ad.action_slot = slot
        _remove_nla(ad)
        return "active"
    track = ad.nla_tracks.get(NLA_TRACK) or ad.nla_tracks.new()
    track.name = NLA_TRACK
    for strip in list(track.strips):
        track.strips.remove(strip)
    start = int(action.frame_range[0])
    strip = track.strips.new(action.name, start, action)
    strip.action_slot = slot
    return "nla"


def _remove_nla(ad) -> None:
    track = ad.nla_tracks.get(NLA_TRACK)
    if track is not None:
        ad.nla_tracks.remove(track)


def baked_channelbag(id_block):
    """The channelbag of the baker's action that animates ``id_block`` (active or in our NLA track),
    or ``None``."""
    ad = id_block.animation_data
    if ad is None:
        return None
    candidates = []
    if is_owned(ad.action):
        candidates.append((ad.action, ad.action_slot))
    track = ad.nla_tracks.get(NLA_TRACK)
    if track is not None:
        candidates.extend((s.action, s.action_slot) for s in track.strips if is_owned(s.action))
    for action, slot in candidates:
        if slot is not None:
            bag = channelbag(action, slot, create=False)
            if bag is not None:
                return bag
    return None


def unassign(id_block, action) -> None:
    """Stop ``id_block`` playing the baker's ``action`` (active slot or NLA track)."""
    ad = id_block.animation_data
    if ad is None:
        return
    if ad.action == action:
        ad.action = None
    _remove_nla(ad)
