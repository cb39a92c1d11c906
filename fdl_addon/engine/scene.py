"""Running an FDL scene: the scene's modules render Tracks, synchronisation merges them.

One-way flow: FDL -> Lip-Sync / Facial Expression / Eye Behaviour modules -> Tracks ->
synchronisation -> FAP stream. The scene lasts as long as its longest part (the speech recording,
a storyboard or the viseme script). Durations are frames at the scene's frame rate; asking for
another frame rate resamples the finished stream so timing in seconds (and sync with the audio)
is kept.
"""

from __future__ import annotations

import os

from .expressions import ExpressionDatabase, ExpressionModule
from .fdl import Scene, load_scene
from .stream import FapStream
from .sync import synchronise
from .track import FapModule


def mouth_module(scene: Scene) -> FapModule | None:
    """The Lip-Sync module for speech, or a viseme script's mouth, or None."""
    if scene.speech is not None:
        from .lipsync import LipSyncModule

        return LipSyncModule(scene.speech.sound, scene.speech.text, blending=scene.blending)
    if scene.visemes:
        if scene.blending == "linear":
            from .visemes import VisemeModule

            return VisemeModule(scene.visemes)
        from .lipsync import CoarticulationModule

        return CoarticulationModule(scene.visemes)
    return None


def eye_module(scene: Scene) -> FapModule | None:
    if not scene.eyes:
        return None
    from .eyes import EyeModule

    return EyeModule(scene.eyes, talking=scene.speech is not None or bool(scene.visemes))


def render_scene(scene: Scene, fps: float | None = None, seed: int | None = None,
                 mouth: FapModule | None = None) -> FapStream:
    """The synchronised FAP stream of a loaded scene (``mouth``: the scene's mouth module, made already)."""
    seed = scene.seed if seed is None else int(seed)
    rate = scene.fps
    expression = ExpressionModule(scene.expressions, ExpressionDatabase.load(scene.databases)) \
        if scene.expressions else None
    modules = {"expression": expression, "mouth": mouth or mouth_module(scene), "eyes": eye_module(scene)}
    active = {k: m for k, m in modules.items() if m is not None}
    n_frames = max([m.n_frames(rate) for m in active.values()] or [0])
    tracks = {k: m.render(n_frames, rate, seed + i) for i, (k, m) in enumerate(active.items())}
    stream = synchronise(n_frames, rate, idle_head=scene.head != "none", seed=seed,
                         name=scene.output.name, **tracks)
    if fps is not None and abs(fps - rate) > 1e-9:
        stream = stream.resample(fps)
    return stream


def run_fdl(path: str | os.PathLike, fps: float | None = None, seed: int | None = None) -> FapStream:
    """Load the FDL scene at ``path`` and render it."""
    return render_scene(load_scene(path), fps=fps, seed=seed)
