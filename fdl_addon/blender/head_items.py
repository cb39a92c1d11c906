"""The head storyboard being edited, stored in the .blend: ``Scene.fdl_head_storyboard``.

:class:`FDL_HeadItem` is one gesture (``nod``, ``shake``, ``tilt``, ``turn``, ``emphasis``,
``still``, ``idle``)
with the fields its FDL entry takes; :func:`head_to_items` and :func:`items_to_head` convert
between the list and the engine's :class:`~fdl_addon.engine.storyboard.HeadEntry` values. Like the
expression and eye lists (``Scene.fdl``) it holds the active head's FDL scene's storyboard, and
edits mark the scene's storyboards as unsaved.
"""

from __future__ import annotations

import bpy
from bpy.props import CollectionProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from ..engine.storyboard import HEAD_SIGNATURES, MAX_HEAD_DEGREES, TILT_SIDES, TURN_DIRECTIONS, HeadEntry

_GESTURE_HELP = {
    "nod": "Nod: head pitch down and back, two or three cycles; degrees peak to peak",
    "shake": "Shake: head yaw side to side; degrees peak to peak",
    "tilt": "Tilt the head toward a shoulder by some degrees, hold, and come back",
    "turn": "Turn the head toward a direction by some degrees, hold, and come back",
    "emphasis": "A quick nod on each stressed word of the speech",
    "still": "Hold the head still (no idle motion)",
    "idle": "Subtle idle (Perlin) head motion",
}
GESTURE_ITEMS = [(g, g, _GESTURE_HELP.get(g, g)) for g in HEAD_SIGNATURES]
SIDE_ITEMS = [(s, s, f"Toward the face's own {s} shoulder") for s in TILT_SIDES]
TURN_ITEMS = [(d, d, f"Turn {d}") for d in TURN_DIRECTIONS]


def _mark_dirty(self, context):
    if context.scene is not None and hasattr(context.scene, "fdl"):
        context.scene.fdl.storyboard_dirty = True


class FDL_HeadItem(bpy.types.PropertyGroup):
    """One gesture of the head storyboard; which fields apply depends on the gesture."""

    gesture: EnumProperty(name="Gesture", items=GESTURE_ITEMS, default="nod", update=_mark_dirty)
    frames: IntProperty(name="Frames", description="How long the gesture lasts, in frames",
                        default=50, min=1, soft_max=1000, update=_mark_dirty)
    degrees: FloatProperty(name="Degrees", description="Peak-to-peak swing of a nod or shake, angle of a tilt "
                           "or turn", default=10.0, min=0.0, max=MAX_HEAD_DEGREES, update=_mark_dirty)
    side: EnumProperty(name="Side", items=SIDE_ITEMS, default="left", update=_mark_dirty)
    direction: EnumProperty(name="Direction", items=TURN_ITEMS, default="left", update=_mark_dirty)


class FDL_HeadStoryboard(bpy.types.PropertyGroup):
    """The head storyboard's entries and the active one."""

    items: CollectionProperty(type=FDL_HeadItem)
    index: IntProperty(name="Active Gesture", default=0)


def head_fields(gesture: str) -> list[str]:
    """The item properties a gesture uses, in FDL argument order (frames last): the argument kinds
    of :data:`~fdl_addon.engine.storyboard.HEAD_SIGNATURES` are the property names."""
    return list(HEAD_SIGNATURES[gesture])


def head_to_items(storyboard, entries) -> None:
    """Fill the list from engine entries."""
    storyboard.items.clear()
    for e in entries:
        item = storyboard.items.add()
        item.gesture, item.frames = e.gesture, e.frames
        if e.degrees is not None:
            item.degrees = e.degrees
        if e.gesture == "tilt":
            item.side = e.direction
        elif e.gesture == "turn":
            item.direction = e.direction
    storyboard.index = min(storyboard.index, max(len(entries) - 1, 0))


def items_to_head(storyboard) -> list[HeadEntry]:
    """Engine entries from the list (validated later, when saved)."""
    entries = []
    for k, item in enumerate(storyboard.items, 1):
        used = head_fields(item.gesture)
        direction = item.side if "side" in used else item.direction if "direction" in used else None
        entries.append(HeadEntry(item.gesture, int(item.frames), k,
                                 degrees=round(float(item.degrees), 4) if "degrees" in used else None,
                                 direction=direction))
    return entries


def describe_head(item) -> str:
    """A short FDL-like line for a head entry (without its duration)."""
    parts = [item.gesture]
    for name in head_fields(item.gesture):
        if name == "degrees":
            parts.append(f"{item.degrees:g}°")
        elif name != "frames":
            parts.append(getattr(item, name))
    return " ".join(parts)


# ------------------------------------------------------------------------------------------------
# Registration
classes = (FDL_HeadItem, FDL_HeadStoryboard)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.fdl_head_storyboard = PointerProperty(type=FDL_HeadStoryboard)


def unregister() -> None:
    del bpy.types.Scene.fdl_head_storyboard
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
