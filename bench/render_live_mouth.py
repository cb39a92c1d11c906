"""Render the live mouth beside the offline aligner's on a head: a labelled contact sheet, one
column per moment of the recording, the live path's mouth (what the microphone's listener shows)
above the offline ``align`` of the same recording with its transcript.

    python bench/render_live_mouth.py [--speech WAV] [--text TXT] [--head round|long|ict|suzanne]
                                      [--frames 12] [--size 200] [--out out/live]

The recording goes through the live path as fast as it is read (the classes do not depend on the
pace: :func:`~fdl_addon.engine.interactive.listen.live_speech`); the offline mouth is the lip-sync
module's own track (visemes, coarticulation, speech activity). The moments are the middles of the
offline viseme segments of two frames or more, spread over the recording. Only the mouth FAPs are
baked, so the rest of the face stays still. Writes ``<name>_<k>_{live,offline}.png`` and
``<name>_live_sheet.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from render_heads import HEADS, contact_sheet, load_head, stage  # noqa: E402

from fdl_addon.blender.anim import bake  # noqa: E402
from fdl_addon.engine.faps import MOUTH, columns  # noqa: E402
from fdl_addon.engine.interactive.listen import live_speech  # noqa: E402
from fdl_addon.engine.lipsync.align import Aligner  # noqa: E402
from fdl_addon.engine.lipsync.audio import read_audio  # noqa: E402
from fdl_addon.engine.lipsync.coarticulation import mouth_track  # noqa: E402
from fdl_addon.engine.lipsync.phonemes import viseme_segments  # noqa: E402
from fdl_addon.engine.stream import FapStream  # noqa: E402
from fdl_addon.engine.visemes import VISEME_NAMES, viseme_table  # noqa: E402

FPS = 25.0
ROWS = ("live", "offline")


def mouths(speech: Path, text: Path) -> tuple[np.ndarray, np.ndarray, list]:
    """(live, offline) mouth FAPs per frame (other FAPs zero), and the offline viseme segments."""
    audio = read_audio(speech)
    segments = viseme_segments(list(Aligner().align(audio, text).phones))
    stream, _ = live_speech(speech, FPS, pace=False)
    n = len(stream.values)
    mouth = columns(MOUTH)
    live, offline = np.zeros((n, 68)), np.zeros((n, 68))
    live[:, mouth] = stream.values[:, mouth]
    track = mouth_track(segments, n, FPS, viseme_table())
    offline[:, mouth] = (track.values * track.weight)[:, mouth]
    return live, offline, segments


def moments(segments: list, count: int) -> list[tuple[int, str]]:
    """(frame, viseme name) at the middles of the segments of two frames or more, ``count`` of them
    spread evenly."""
    found = [(int(round(0.5 * (s.start + s.end) * FPS)), VISEME_NAMES[s.viseme]) for s in segments
             if s.viseme and (s.end - s.start) * FPS >= 2.0]
    if len(found) > count:
        found = [found[int(i)] for i in np.linspace(0, len(found) - 1, count)]
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speech", type=Path, default=ROOT / "sample_scenes" / "speech.wav")
    parser.add_argument("--text", type=Path, default=None, help="its transcript (default: beside it, .txt)")
    parser.add_argument("--head", choices=HEADS, default="round")
    parser.add_argument("--frames", type=int, default=12, help="moments shown")
    parser.add_argument("--size", type=int, default=200, help="image width in pixels")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "live")
    parser.add_argument("--rig-dir", type=Path, default=ROOT / "rigs")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    live, offline, segments = mouths(args.speech, args.text or args.speech.with_suffix(".txt"))
    shown = moments(segments, args.frames)
    rows = np.array([live[k] for k, _ in shown] + [offline[k] for k, _ in shown])
    mesh, armature = load_head(args.head, args.rig_dir)
    scene = bpy.context.scene
    # one pose per frame: the scene takes the stream's rate, or resampling would blend neighbours
    report = bake.bake(FapStream(rows, np.ones_like(rows, dtype=bool), FPS, "live"), mesh, armature,
                       scene=scene, fit_scene=True)
    stage(scene, mesh, "workbench", args.size, 1)
    paths = []
    for r, row in enumerate(ROWS):
        for c in range(len(shown)):
            scene.frame_set(report.frame_start + r * len(shown) + c)
            paths.append(args.out / f"{args.speech.stem}_{c:02d}_{row}.png")
            scene.render.filepath = str(paths[-1])
            bpy.ops.render.render(write_still=True)
    labels = [f"{ROWS[0]} " * (c == 0) + f"{k / FPS:.2f}s {name}" for c, (k, name) in enumerate(shown)]
    labels += [ROWS[1]] + [""] * (len(shown) - 1)
    sheet = contact_sheet(f"{args.speech.stem}_live", paths, args.out, cols=len(shown), labels=labels)
    print(f"contact sheet {sheet}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
