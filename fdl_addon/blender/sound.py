"""Speech in the timeline: the scene's recording as a sound strip in the sequencer.

A bake of a scene with speech places the ``.wav`` on the frame the animation starts and replaces
the strip an earlier bake added (strips carry the custom property :data:`STRIP_PROP`); a bake
without speech removes it. Playback is set to follow the audio so lips and sound stay in sync.
"""

from __future__ import annotations

import os
from pathlib import Path

import bpy

from ..engine.errors import AudioError

#: Custom property marking the sound strip the add-on placed.
STRIP_PROP = "fdl_speech"
STRIP_NAME = "FDL speech"


def speech_strips(scene) -> list:
    """The strips an earlier bake placed."""
    editor = scene.sequence_editor
    if editor is None:
        return []
    return [s for s in editor.strips_all if s.get(STRIP_PROP)]


def _free_channel(editor, start: int, end: int) -> int:
    """The lowest channel with nothing overlapping frames ``start``..``end``."""
    busy = {s.channel for s in editor.strips_all
            if s.frame_final_start < end and s.frame_final_end > start}
    channel = 1
    while channel in busy:
        channel += 1
    return channel


def remove_speech(scene) -> int:
    """Remove the strips the add-on placed (and their sound datablocks when nothing else uses
    them); returns how many went."""
    strips = speech_strips(scene)
    sounds = {s.sound for s in strips if getattr(s, "sound", None) is not None}
    editor = scene.sequence_editor
    for strip in strips:
        editor.strips.remove(strip)
    for sound in sounds:
        if sound.users == 0:
            bpy.data.sounds.remove(sound)
    return len(strips)


def place_speech(scene, wav: str | os.PathLike, start_frame: int):
    """Put ``wav`` in the sequencer on ``start_frame``, replacing the strip placed before; the
    scene's frame rate must already be the animation's (the strip length follows from it)."""
    path = Path(wav)
    if not path.is_file():
        raise AudioError("speech recording not found", path)
    remove_speech(scene)
    editor = scene.sequence_editor or scene.sequence_editor_create()
    channel = _free_channel(editor, start_frame, start_frame + 1)
    try:
        strip = editor.strips.new_sound(STRIP_NAME, str(path), channel, int(start_frame))
    except RuntimeError as exc:
        raise AudioError(f"Blender cannot load the recording: {str(exc).strip()}", path) from None
    strip[STRIP_PROP] = True
    scene.sync_mode = "AUDIO_SYNC"
    return strip
