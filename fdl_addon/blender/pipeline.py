"""The one bake path, from an input file to an animated head with its speech in the timeline,
shared by the operators and both command lines.

Split in two so that the operators can run the slow half off Blender's main thread:
:func:`prepare` runs the engine (FDL scene -> FAP stream, or a ``.fap`` file read) and touches no
Blender data; :func:`apply` bakes the stream onto one head and places or removes that head's speech
strip, on the main thread (refusing while the head's FAP map list holds an edit the map could
not take, and reloading that list afterwards). :func:`clear` undoes :func:`apply` for one head.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..engine.errors import FDLInputError
from ..engine.stream import FapStream
from . import bake, fapio, fapmap_list, rigmap, sound

FDL_SUFFIXES = (".fdl", ".lua")


@dataclass
class Prepared:
    """The engine's result for one input file: the FAP stream and the recording to play with it."""

    source: Path
    stream: FapStream
    speech: Path | None = None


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


def prepare(source: str | os.PathLike, fps: float | None = None, seed: int | None = None,
            look: Mapping[str, float | None] | None = None) -> Prepared:
    """Run the engine on ``source`` (``.fdl``/``.lua`` scene or ``.fap`` file). ``look`` overrides the
    FDL scene's look controls (``Look`` attribute -> value; None keeps the FDL's). Pure Python:
    safe to call from a worker thread."""
    path = Path(source).expanduser()
    if not path.is_file():
        raise FDLInputError("input file not found", path)
    overrides = {k: v for k, v in (look or {}).items() if v is not None}
    suffix = path.suffix.lower()
    if suffix in FDL_SUFFIXES:
        from ..engine.fdl import load_scene
        from ..engine.scene import render_scene

        scene = load_scene(path)
        stream = render_scene(scene, fps=fps, seed=seed, look=scene.look.with_(**overrides))
        speech = scene.speech.sound if scene.speech is not None else None
        return Prepared(path.resolve(), stream, speech)
    if suffix == ".fap":
        if overrides:
            raise FDLInputError("the look controls (gains, share, smoothing) apply to FDL scenes, not to "
                                ".fap files", path)
        stream = fapio.read_for_bake(path)
        if fps and abs(fps - stream.fps) > 1e-9:
            stream = stream.resample(fps)
        return Prepared(path.resolve(), stream)
    raise FDLInputError(f"expected an FDL scene (.fdl) or a FAP file (.fap), got {path.suffix or 'no suffix'!r}",
                        path)


def apply(prepared: Prepared, mesh, armature=None, *, scene, start_frame: int = 1, fit_scene: bool = False,
          influence: float = 1.0) -> Outcome:
    """Bake a prepared stream onto ``mesh`` (and ``armature``) in ``scene``; the head's speech strip
    follows the bake (placed on ``start_frame``, or removed when the input has no speech). Other
    heads, their strips and the scene's timing (unless ``fit_scene``) are left alone."""
    fapmap_list.check(mesh)
    report = bake.bake(prepared.stream, mesh, armature, scene=scene, start_frame=start_frame,
                       fit_scene=fit_scene, influence=influence)
    fapmap_list.refresh(mesh)
    strip_name = None
    if prepared.speech is not None:
        strip_name = sound.place_speech(scene, prepared.speech, start_frame, mesh.name).name
    else:
        sound.remove_speech(scene, mesh.name)
    return Outcome(report, strip_name, list(report.warnings))


def clear(scene, mesh) -> bool:
    """Remove the head's bake and its speech strip; False when nothing was baked."""
    if not rigmap.has_map(mesh):
        raise FDLInputError(f"object {mesh.name!r} has no FAP map, so it carries no bake")
    removed = bake.clear(mesh)
    return bool(sound.remove_speech(scene, mesh.name)) or removed
