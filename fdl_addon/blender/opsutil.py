"""What every FDL operator shares: finding the head, saying why an operator is disabled, and
turning failures into Blender reports (the engine's message, never a traceback).

An operator subclasses :class:`FDLOperator`, writes ``disabled_reason(cls, context)`` returning
None when it can run, and wraps its work in :meth:`FDLOperator.guarded`.
"""

from __future__ import annotations

import os
import traceback
from pathlib import Path

import bpy

from ..engine.errors import FDLInputError
from . import bake, rigmap
from .props import active_head


def settings(context):
    return context.scene.fdl


def head_of(context):
    """The head to work on: the panel's chosen head, else the active object when it is a mesh."""
    return active_head(context.scene) if context.scene is not None else None


def head_reason(context) -> str | None:
    """Why there is no head mesh to work on (None when there is one)."""
    return "Choose a head mesh (or make one active)" if head_of(context) is None else None


def object_mode_head_reason(context) -> str | None:
    """Why a head cannot be set up now: no head, or not in Object Mode (None when it can)."""
    if head_of(context) is None:
        return head_reason(context)
    return "Switch to Object Mode first" if context.mode != "OBJECT" else None


def baked_head_reason(context, missing: str) -> str | None:
    """Why there is no baked head to work on; ``missing`` ends the reason when the head has no bake."""
    reason = mapped_head_reason(context)
    if reason is None and bake.baked_action(head_of(context)) is None:
        reason = f"{head_of(context).name} {missing}"
    return reason


def mapped_head_reason(context) -> str | None:
    """Why there is no head to animate (None when there is one)."""
    head = head_of(context)
    if head is None:
        return "Choose a head: a mesh with a FAP map (or make one active)"
    if not rigmap.has_map(head):
        return f"{head.name} has no FAP map yet: generate FAP shape keys for it first"
    return None


def marked_vertices_reason(context) -> str | None:
    """Why no feature point can be marked from the selection (None when it can)."""
    obj = context.edit_object
    if obj is None or obj.type != "MESH":
        return "Select vertices of a head mesh in Edit Mode"
    if obj.data.total_vert_sel == 0:
        return "Select the vertices that mark the feature point"
    return None


def scene_path(context) -> Path | None:
    text = settings(context).fdl_path
    return Path(bpy.path.abspath(text)) if text else None


def scene_file_reason(context) -> str | None:
    path = scene_path(context)
    if path is None:
        return "Choose an FDL scene file first"
    if not path.is_file():
        return f"FDL scene file not found: {path}"
    return None


class FDLOperator:
    """Mixin for the add-on's operators: ``poll`` asks ``disabled_reason`` and shows its text."""

    @classmethod
    def disabled_reason(cls, context) -> str | None:
        return None

    @classmethod
    def poll(cls, context):
        if context.scene is None or not hasattr(context.scene, "fdl"):
            cls.poll_message_set("The FDL add-on is not set up in this scene")
            return False
        reason = cls.disabled_reason(context)
        if reason:
            cls.poll_message_set(reason)
            return False
        return True

    def guarded(self, work) -> set[str]:
        """Run ``work()`` (returning a report line or None); failures become ERROR reports."""
        try:
            message = work()
        except FDLInputError as exc:
            self.report({"ERROR"}, " ".join(str(exc).split()))
            return {"CANCELLED"}
        except Exception as exc:  # noqa: BLE001  (a report, not a traceback, for the user)
            if os.environ.get("FDL_DEBUG"):
                traceback.print_exc()
            self.report({"ERROR"}, f"Internal error: {type(exc).__name__}: {exc}")
            return {"CANCELLED"}
        if message:
            self.report({"INFO"}, message)
        return {"FINISHED"}

    def report_warnings(self, warnings) -> None:
        for warning in warnings:
            self.report({"WARNING"}, warning)
