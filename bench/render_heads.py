"""Render both bundled heads at rest, in joy, in surprise and on the open-jaw viseme "a".

    python bench/render_heads.py [--out out/heads] [--engine workbench|cycles] [--size 320]

Poses come from the engine's own data (``expressions.json``, ``visemes.json``), are baked onto each
rig as a four-frame FAP stream by the add-on's baker and rendered with a camera and lights added to
the scene. Writes ``<head>_<pose>.png`` per image and, when Pillow is installed, ``sheet.png``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from fdl_addon.blender import bake, rigmap  # noqa: E402
from fdl_addon.engine.fapdata import DATA_DIR, load_fapsets  # noqa: E402
from fdl_addon.engine.stream import FapStream  # noqa: E402
from fdl_addon.engine.visemes import viseme_number, viseme_table  # noqa: E402

RIG_FILES = {"round": "round_head.blend", "long": "long_head.blend"}
POSES = ("rest", "joy", "surprise", "viseme_a")


def pose_stream() -> FapStream:
    expressions = load_fapsets(DATA_DIR / "expressions.json", "expressions")
    values = np.zeros((len(POSES), 68))
    values[1] = expressions["joy"]
    values[2] = expressions["surprise"]
    values[3] = viseme_table()[viseme_number("a")]
    return FapStream(values, np.ones_like(values, dtype=bool), 25.0, "poses")


def stage(scene, mesh, engine: str, size: int, samples: int) -> None:
    """Camera framing the face, lights and render settings."""
    fp = rigmap.feature_points(mesh)
    face_height = fp["4.3"][1] - fp["2.1"][1]          # chin to brow
    frame_height = 2.3 * face_height
    centre_z = fp["2.1"][1] + 0.75 * face_height
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.data.lens = 85
    cam.data.sensor_fit = "VERTICAL"
    distance = 12.0
    yaw = math.radians(15)
    cam.location = (distance * math.sin(yaw), -distance * math.cos(yaw), centre_z)
    cam.rotation_euler = (math.radians(90), 0.0, yaw)
    cam.data.sensor_height = frame_height * cam.data.lens / distance
    scene.camera = cam
    scene.render.resolution_x = size
    scene.render.resolution_y = int(size * 1.15)
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    if engine == "cycles":
        scene.render.engine = "CYCLES"
        scene.cycles.samples = samples
        scene.cycles.device = "CPU"
        world = bpy.data.worlds.new("World")
        world.color = (0.12, 0.12, 0.14)
        scene.world = world
        from mathutils import Vector

        target = Vector((0.0, 0.0, centre_z))
        lights = (("Key", (4, -7, 4), 500), ("Fill", (-6, -5, 1), 150), ("Rim", (1, 6, 5), 300))
        for name, loc, energy in lights:
            light = bpy.data.objects.new(name, bpy.data.lights.new(name, "AREA"))
            light.data.energy = energy
            light.data.size = 4
            light.location = loc
            light.rotation_euler = (target - Vector(loc)).to_track_quat("-Z", "Y").to_euler()
            scene.collection.objects.link(light)
    else:
        world = bpy.data.worlds.new("World")
        world.color = (0.16, 0.17, 0.2)
        scene.world = world
        scene.render.engine = "BLENDER_WORKBENCH"
        shading = scene.display.shading
        shading.light = "STUDIO"
        shading.color_type = "MATERIAL"
        shading.show_specular_highlight = True
        shading.show_cavity = True
        shading.cavity_type = "WORLD"
        shading.show_shadows = False
        scene.display.render_aa = "8"


def render_rig(which: str, rig_dir: Path, out: Path, engine: str, size: int, samples: int) -> list[Path]:
    bpy.ops.wm.open_mainfile(filepath=str(rig_dir / RIG_FILES[which]), load_ui=False)
    mesh, armature = rigmap.find_rig(None)
    scene = bpy.context.scene
    report = bake.bake(pose_stream(), mesh, armature, scene=scene)
    for warning in report.warnings:
        print(f"{which}: warning: {warning}")
    stage(scene, mesh, engine, size, samples)
    written = []
    for i, pose in enumerate(POSES):
        scene.frame_set(report.frame_start + i)
        path = out / f"{which}_{pose}.png"
        scene.render.filepath = str(path)
        bpy.ops.render.render(write_still=True)
        written.append(path)
    return written


def contact_sheet(paths: list[Path], out: Path) -> Path | None:
    try:
        from PIL import Image
    except ImportError:
        return None
    images = [Image.open(p) for p in paths]
    w, h = images[0].size
    cols = len(POSES)
    rows = (len(images) + cols - 1) // cols
    sheet = Image.new("RGB", (cols * w, rows * h), "white")
    for k, im in enumerate(images):
        sheet.paste(im, ((k % cols) * w, (k // cols) * h))
    path = out / "sheet.png"
    sheet.save(path)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "heads")
    parser.add_argument("--engine", choices=("workbench", "cycles"), default="workbench")
    parser.add_argument("--size", type=int, default=320, help="image width in pixels")
    parser.add_argument("--samples", type=int, default=16, help="Cycles samples")
    parser.add_argument("--heads", nargs="+", choices=sorted(RIG_FILES), default=["round", "long"])
    parser.add_argument("--rig-dir", type=Path, default=ROOT / "rigs", help="where the .blend rigs are")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    paths = []
    for which in args.heads:
        paths += render_rig(which, args.rig_dir, args.out, args.engine, args.size, args.samples)
    sheet = contact_sheet(paths, args.out)
    print(f"rendered {len(paths)} images into {args.out} in {time.perf_counter() - start:.1f} s"
          + (f"; contact sheet {sheet}" if sheet else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
