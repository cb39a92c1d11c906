"""One bake, from an input file to an animated head with its speech in the timeline.

Split in two so that the operators can run the slow half off Blender's main thread:
:func:`prepare` runs the engine (FDL scene -> FAP stream, or a ``.fap`` file read) and touches no
Blender data; :func:`apply` bakes the stream onto the head and places or removes the speech strip
on the main thread. :func:`bake_source` does both, for the command line and scripts.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..engine.errors import FDLInputError
from ..engine.stream import FapStream
from . import bake, jobs, rigmap, sound


@dataclass
class Prepared:
    """The engine's result for one input file: the FAP stream and the recording to play with it."""

    source: Path
    stream: FapStream
    speech: Path | None = None
    scene_fps: float | None = None


@dataclass
class Outcome:
    """What a bake did: the baker's report and the speech strip placed (its name), if any."""

    report: bake.BakeReport
    speech_strip: str | None = None
    warnings: list[str] = field(default_factory=list)

    def summary(self) -> str:
        r = self.report
        text = (f"baked {len(r.baked)} FAPs onto frames {r.frame_start}-{r.frame_end} at {r.fps:g} fps "
                f"({r.curves} F-curves, action {r.action!r})")
        return text + (", speech in the sequencer" if self.speech_strip else "")


def prepare(source: str | os.PathLike, fps: float | None = None, seed: int | None = None) -> Prepared:
    """Run the engine on ``source`` (``.fdl``/``.lua`` scene or ``.fap`` file). Pure Python: safe
    to call from a worker thread."""
    path = Path(source).expanduser()
    if path.is_file() and path.suffix.lower() in jobs.FDL_SUFFIXES:
        from ..engine.fdl import load_scene
        from ..engine.scene import render_scene

        scene = load_scene(path)
        stream = render_scene(scene, fps=fps, seed=seed)
        speech = scene.speech.sound if scene.speech is not None else None
        return Prepared(path.resolve(), stream, speech, scene.fps)
    return Prepared(path.resolve(), jobs.load_stream(path, fps, seed))


def apply(prepared: Prepared, mesh, armature=None, *, scene, start_frame: int = 1) -> Outcome:
    """Bake a prepared stream onto ``mesh`` (and ``armature``) in ``scene``; the speech strip
    follows the bake (placed on ``start_frame``, or removed when the input has no speech)."""
    report = bake.bake(prepared.stream, mesh, armature, scene=scene, start_frame=start_frame)
    strip_name = None
    if prepared.speech is not None:
        strip_name = sound.place_speech(scene, prepared.speech, start_frame).name
    else:
        sound.remove_speech(scene)
    return Outcome(report, strip_name, list(report.warnings))


def bake_source(source, mesh=None, *, object_name: str | None = None, scene, fps: float | None = None,
                seed: int | None = None, start_frame: int = 1) -> Outcome:
    """Prepare and apply in one go; ``mesh`` None picks the only head of the file (see
    :func:`.rigmap.find_rig`)."""
    prepared = prepare(source, fps, seed)
    mesh, armature = rigmap.find_rig(mesh, object_name)
    return apply(prepared, mesh, armature, scene=scene, start_frame=start_frame)


def clear(scene, mesh) -> bool:
    """Remove the head's baked animation and the speech strip; False when nothing was baked."""
    if not rigmap.has_map(mesh):
        raise FDLInputError(f"object {mesh.name!r} has no FAP map, so it carries no bake")
    removed = bake.clear(mesh)
    return bool(sound.remove_speech(scene)) or removed
