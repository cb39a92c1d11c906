"""The head storyboard in the FDL panel with the real bpy: loaded into its UI list, edited (add,
change, move, remove), saved to the FDL file with the other storyboards and baked again."""

from __future__ import annotations

from test_ext_operators import PRELUDE


def test_head_storyboard_is_loaded_edited_saved_and_rebaked(run_bpy, rig_blend, scenes):
    main = scenes / "visemes.fdl"
    main.write_text(main.read_text() + '\nhead = { {"nod", 10, 50}, {"still", 20} }\n', encoding="utf-8")
    r = run_bpy(PRELUDE + f"""
from fdl_addon.engine.fdl import load_scene
bpy.ops.wm.open_mainfile(filepath={str(rig_blend)!r}, load_ui=False)
fdl_addon.register()
head = next(o for o in bpy.data.objects if rigmap.has_map(o))
s = bpy.context.scene.fdl
hs = bpy.context.scene.fdl_head_storyboard
s.head = head
s.fdl_path = {str(main)!r}
out = {{"panel": hasattr(bpy.types, "FDL_PT_head_storyboard"), "list": hasattr(bpy.types, "FDL_UL_head")}}
bpy.ops.fdl.storyboard_load()
out["loaded"] = [(i.gesture, i.degrees, i.frames) for i in hs.items]
out["clean_after_load"] = not s.storyboard_dirty
hs.index = 0
bpy.ops.fdl.storyboard_add(storyboard="HEAD")           # a copy of the nod after it
item = hs.items[1]
item.gesture, item.side, item.degrees, item.frames = "tilt", "right", 6.0, 30
bpy.ops.fdl.storyboard_move(storyboard="HEAD", direction="UP")
out["moved_index"] = hs.index
hs.index = 2
bpy.ops.fdl.storyboard_remove(storyboard="HEAD")        # the still entry goes
out["dirty"] = s.storyboard_dirty
out["saved"] = sorted(bpy.ops.fdl.storyboard_save())
scene = load_scene(s.fdl_path)
out["gestures"] = [(e.gesture, e.direction, e.degrees, e.frames) for e in scene.gestures]
out["eyes_kept"] = len(scene.eyes)
out["clean"] = not s.storyboard_dirty
out["baked"] = head.data.shape_keys.animation_data is not None
bpy.ops.fdl.storyboard_load()
out["reloaded"] = [(i.gesture, i.side if i.gesture == "tilt" else None, i.frames) for i in hs.items]
fdl_addon.unregister()
out["unregistered"] = not hasattr(bpy.types.Scene, "fdl_head_storyboard")
report(**out)
""").check()
    assert r["panel"] and r["list"]
    assert r["loaded"] == [["nod", 10.0, 50], ["still", 10.0, 20]] and r["clean_after_load"]
    assert r["moved_index"] == 0 and r["dirty"] and r["saved"] == ["FINISHED"] and r["clean"]
    assert r["gestures"] == [["tilt", "right", 6.0, 30], ["nod", None, 10.0, 50]]
    assert r["eyes_kept"] == 9 and r["baked"]
    assert r["reloaded"] == [["tilt", "right", 30], ["nod", None, 50]]
    assert r["unregistered"]
    text = main.read_text()
    assert text.count("head = {") == 1 and '{"tilt", "right", 6.0, 30},' in text
    assert text.startswith("-- The sample scene driven by a hand-written viseme script")
