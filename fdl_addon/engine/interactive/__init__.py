"""The Interactive Module: runtime facial actions, a streaming engine and "Following Faces".

- :mod:`.streaming`: :class:`StreamingEngine`, facial actions in (eye/expression entries or FDL
  snippets) while it runs, FAP frames out, continuing from the current state.
- :mod:`.gaze`: the paper's rules from a face's place in the image to a pursuit action.
- :mod:`.detectors`: face detectors (OpenCV's YuNet, the default, and Viola–Jones).
- :mod:`.targets`: faces tracked over frames, smoothed, and the one to follow chosen.
- :mod:`.tracker`: face tracking on worker threads (camera or video file).
- :mod:`.session`: :class:`FollowFaces` (tracker + engine, driven per tick) and :func:`pursuit_video`.
- :mod:`.audio_stream`: the microphone, or a recording played like one, in 10 ms blocks.
- :mod:`.mouth_shapes`: sound features per 10 ms hop, the noise floor and speech onset, a rule's class.
- :mod:`.phone_mouth`: mouth classes (closed, narrow, open, rounded) of live speech, from PocketSphinx's
  phone loop run block by block.
- :mod:`.listen`: :class:`Listener` (live speech -> the engine's mouth), :class:`SpeechSession`, :func:`live_speech`.
- :mod:`.cli`: the ``pursuit`` and ``live-speech`` commands.

Importing this package needs neither OpenCV nor the streaming engine's dependencies: names are
loaded on first use.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "StreamingEngine": ".streaming", "FapFrame": ".streaming",
    "FollowFaces": ".session", "pursuit_video": ".session",
    "FaceTracker": ".tracker", "open_source": ".tracker",
    "make_detector": ".detectors", "YunetDetector": ".detectors", "HaarDetector": ".detectors",
    "TargetTracker": ".targets",
    "GazePolicy": ".gaze", "gaze_for": ".gaze",
    "parse_snippet": ".snippets",
    "add_pursuit_parser": ".cli", "add_live_speech_parser": ".cli",
    "Listener": ".listen", "SpeechSession": ".listen", "live_speech": ".listen",
    "FileAudio": ".audio_stream", "Microphone": ".audio_stream",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(module, __name__), name)
