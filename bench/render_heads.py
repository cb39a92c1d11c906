"""Render labelled contact sheets of the heads: at rest, in each of the 11 expressions and on each
of the 14 visemes — the bundled heads, ICT FaceKit's ARKit-keyed face (set up from its own keys) and
Blender's Suzanne (set up from her mesh).

    python bench/render_heads.py [--out out/heads] [--engine workbench|cycles] [--size 240]
                                 [--heads round long ict suzanne] [--files HEAD.glb HEAD.fbx ...]

``--files`` renders any head file (``.blend``, ``.glb``/``.gltf``, ``.vrm``, ``.fbx``): imported
with Blender's own importers, the head found as a bake finds it (keys of a known convention need no
setup; a head without any is set up from its mesh), the character's other meshes following, and
the camera framed from the front on the face itself (its feature points, or the ones Head Setup
would propose from its ARKit keys, else the vertices its recognised keys move).

Poses come from the engine's own data (``expressions.json``, ``visemes.json``), are baked onto each
head as one FAP stream by the add-on's baker and rendered with a camera and lights added to the
scene. Writes ``<head>_<pose>.png`` per image and ``<head>_sheet.png`` (labelled, with OpenCV).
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

from fdl_addon.blender.anim import bake  # noqa: E402
from fdl_addon.blender.heads import rigmap  # noqa: E402
from fdl_addon.blender.heads import setup as headsetup  # noqa: E402
from fdl_addon.engine.expressions import ExpressionDatabase  # noqa: E402
from fdl_addon.engine.stream import FapStream  # noqa: E402
from fdl_addon.engine.visemes import VISEME_NAMES, viseme_table  # noqa: E402

RIG_FILES = {"round": "round_head.blend", "long": "long_head.blend"}
HEADS = ("round", "long", "ict", "suzanne")
EXPRESSIONS = tuple(n for n in ExpressionDatabase.load().names() if n != "neutral")
VISEMES = VISEME_NAMES[1:]
POSES = ("rest", *EXPRESSIONS, *(f"viseme {v}" for v in VISEMES))


def pose_stream() -> FapStream:
    db = ExpressionDatabase.load()
    table = viseme_table()
    rows = [np.zeros(68)] + [db.vector(n) for n in EXPRESSIONS] + [table[i + 1] for i in range(len(VISEMES))]
    values = np.array(rows)
    return FapStream(values, np.ones_like(values, dtype=bool), 25.0, "poses")


def load_file(path: Path):
    """(mesh, armature) of the head in any head file, set up only when its keys follow no convention."""
    suffix = path.suffix.lower()
    if suffix == ".blend":
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
    else:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        if suffix in (".glb", ".gltf", ".vrm"):
            bpy.ops.import_scene.gltf(filepath=str(path))
        elif suffix == ".fbx":
            bpy.ops.import_scene.fbx(filepath=str(path))
        else:
            raise SystemExit(f"{path}: not a head file (.blend, .glb, .gltf, .vrm or .fbx)")
    try:
        return rigmap.find_rig(None)
    except rigmap.RigError:
        meshes = [o for o in bpy.data.objects if o.type == "MESH"]
        if not meshes:
            raise SystemExit(f"{path}: no mesh in the file") from None
        mesh = max(meshes, key=lambda o: len(o.data.vertices))
        headsetup.setup_head(mesh)
        return mesh, None


def load_head(which: str, rig_dir: Path):
    """(mesh, armature) of a head, set up when it is not a bundled one."""
    if which not in HEADS:
        return load_file(Path(which))
    if which in RIG_FILES:
        bpy.ops.wm.open_mainfile(filepath=str(rig_dir / RIG_FILES[which]), load_ui=False)
        return rigmap.find_rig(None)
    if which == "ict":
        bpy.ops.wm.open_mainfile(filepath=str(rig_dir / "thirdparty" / "ict_face.blend"), load_ui=False)
        mesh = bpy.data.objects["ICTFace"]
        headsetup.setup_keyed_head(mesh)
        return mesh, None
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_monkey_add()
    mesh = bpy.context.active_object
    headsetup.setup_head(mesh)
    return mesh, None


def face_frame(mesh) -> tuple[np.ndarray, float]:
    """The face's centre (world coordinates) and the height to frame: brows to chin from the
    feature points (marked, or proposed from ARKit keys), else the box of the vertices the head's
    recognised keys move."""
    fp = rigmap.feature_points(mesh)
    if not rigmap.FAPU_FEATURE_POINTS <= set(fp) and rigmap.known_keys(mesh).get("arkit"):
        groups, _ = headsetup.proposed_points(mesh)          # a head with no setup: where setup would mark
        fp = rigmap.average_points(rigmap.local_to_face(rigmap.basis_coords(mesh)), groups)
    world = np.array(mesh.matrix_world)
    if {"2.1", "3.5"} <= set(fp) and rigmap.FAPU_FEATURE_POINTS <= set(fp):
        brow = fp["4.3"][1] if "4.3" in fp else fp["3.5"][1] + 0.5 * rigmap.compute_fapu(fp)["ENS0"]
        chin = fp["2.1"][1]
        local = [rigmap.face_to_local(np.array([0.0, y, fp["2.1"][2]])) for y in (chin, brow)]
    else:
        names = [n for found in rigmap.known_keys(mesh).values() for n in found.values()]
        moved = np.zeros(len(mesh.data.vertices))
        for delta in headsetup.key_motion(mesh, names).values():
            moved = np.maximum(moved, np.linalg.norm(delta, axis=1))
        co = rigmap.basis_coords(mesh)[moved > 0.1 * moved.max()] if moved.max() > 0 else rigmap.basis_coords(mesh)
        low, high = co.min(axis=0), co.max(axis=0)
        pad = 0.15 * (high - low)                   # the moving parts' box, with the brow and chin around
        local = [low - pad, high + pad]
    ends = [(world @ np.append(v, 1.0))[:3] for v in local]
    height = abs(ends[1][2] - ends[0][2]) or float(np.linalg.norm(ends[1] - ends[0]))
    return 0.5 * (ends[0] + ends[1]), height


def stage(scene, mesh, engine: str, size: int, samples: int) -> None:
    """Camera framing the face from brows to chin, from the front, lights and render settings."""
    centre, face_height = face_frame(mesh)
    # the face fills the frame (brows to chin, a small margin around): the mouth is what is judged
    # (and room below the chin for an open jaw)
    frame_height = 1.35 * face_height
    centre_z = float(centre[2]) - 0.05 * face_height
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.data.lens = 85
    cam.data.sensor_fit = "VERTICAL"
    distance = 12.0 * max(face_height, 1e-3) / 0.4        # the bundled heads' faces are about 0.4 high
    yaw = 0.0                                             # from the front
    cam.location = (float(centre[0]) + distance * math.sin(yaw), float(centre[1]) - distance * math.cos(yaw),
                    centre_z)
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

        target = Vector((float(centre[0]), float(centre[1]), centre_z))
        scale = distance / 12.0
        lights = (("Key", (4, -7, 4), 500), ("Fill", (-6, -5, 1), 150), ("Rim", (1, 6, 5), 300))
        for name, loc, energy in lights:
            light = bpy.data.objects.new(name, bpy.data.lights.new(name, "AREA"))
            light.data.energy = energy * scale ** 2
            light.data.size = 4 * scale
            light.location = target + Vector(loc) * scale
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


def render_rig(which: str, rig_dir: Path, out: Path, engine: str, size: int, samples: int,
               label: str) -> list[Path]:
    mesh, armature = load_head(which, rig_dir)
    scene = bpy.context.scene
    # one pose per frame: the scene takes the stream's rate, or resampling would blend neighbours
    report = bake.bake(pose_stream(), mesh, armature, scene=scene, fit_scene=True)
    for warning in report.warnings:
        print(f"{label}: warning: {warning}")
    stage(scene, mesh, engine, size, samples)
    written = []
    for i, pose in enumerate(POSES):
        scene.frame_set(report.frame_start + i)
        path = out / f"{label}_{pose.replace(' ', '_')}.png"
        scene.render.filepath = str(path)
        bpy.ops.render.render(write_still=True)
        written.append(path)
    return written


def contact_sheet(which: str, paths: list[Path], out: Path, cols: int = 7, labels=POSES) -> Path:
    """One sheet of the images, each with its label, ``which`` at the bottom (OpenCV: the project's
    own dependency): ``<which>_sheet.png``."""
    import cv2

    images = [cv2.imread(str(p)) for p in paths]
    h, w = images[0].shape[:2]
    rows = (len(images) + cols - 1) // cols
    sheet = np.full((rows * h, cols * w, 3), 255, np.uint8)
    for k, (im, pose) in enumerate(zip(images, labels, strict=True)):
        y, x = (k // cols) * h, (k % cols) * w
        sheet[y:y + h, x:x + w] = im
        cv2.putText(sheet, pose, (x + 6, y + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(sheet, which, (6, rows * h - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2, cv2.LINE_AA)
    path = out / f"{which}_sheet.png"
    cv2.imwrite(str(path), sheet)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "heads")
    parser.add_argument("--engine", choices=("workbench", "cycles"), default="workbench")
    parser.add_argument("--size", type=int, default=240, help="image width in pixels")
    parser.add_argument("--samples", type=int, default=16, help="Cycles samples")
    parser.add_argument("--heads", nargs="+", choices=HEADS, default=None)
    parser.add_argument("--files", nargs="+", type=Path, default=[], help="head files to render as well")
    parser.add_argument("--rig-dir", type=Path, default=ROOT / "rigs", help="where the .blend rigs are")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    count, sheets = 0, []
    heads = list(HEADS) if args.heads is None and not args.files else list(args.heads or [])
    for which in heads + [str(f) for f in args.files]:
        label = Path(which).name.replace(".", "_") if which not in HEADS else which
        paths = render_rig(which, args.rig_dir, args.out, args.engine, args.size, args.samples, label)
        sheets.append(contact_sheet(label, paths, args.out))
        count += len(paths)
    print(f"rendered {count} images into {args.out} in {time.perf_counter() - start:.1f} s; "
          f"contact sheets {', '.join(str(p) for p in sheets)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
