"""The baker's output: one named action with a KEY slot (shape keys on the Key datablock) and an
OBJECT slot (bones on the armature), a key per frame, scene timing from the stream, rebakes that
replace only what the baker wrote, clamping and unmapped FAPs reported once."""

import bpy
import numpy as np
import pytest
from rigtools import open_rig, stream_of

from fdl_addon.blender import action_api, bake

FRAMES = [{3: 10 * i, 5: -20 * i, 19: 40 * i, 23: 1000 * i, 48: 500 * i, 31: 30 * i} for i in range(12)]


def curves(bag):
    return {(fc.data_path, fc.array_index): fc for fc in bag.fcurves}


def test_shape_keys_go_on_the_key_datablock_and_bones_on_the_armature():
    mesh, armature = open_rig("long")
    report = bake.bake(stream_of(FRAMES), mesh, armature)
    key = mesh.data.shape_keys
    action = key.animation_data.action
    assert action.name == "FDL LongHead" == report.action
    assert key.animation_data.action_slot.target_id_type == "KEY"
    assert armature.animation_data.action == action
    assert armature.animation_data.action_slot.target_id_type == "OBJECT"
    assert mesh.animation_data is None                       # the mesh object itself is untouched
    key_curves = curves(action_api.baked_channelbag(key))
    path = 'key_blocks["FAP_31_raise_l_i_eyebrow"].value'
    assert (path, 0) in key_curves
    frames, values = action_api.read_fcurve(key_curves[(path, 0)])
    assert frames.tolist() == list(range(1, 13))
    assert 31 in report.baked and values[-1] > values[1] > 0
    bone_curves = curves(action_api.baked_channelbag(armature))
    for bone in ("head", "jaw", "eye.L"):
        for i in range(4):
            assert (f'pose.bones["{bone}"].rotation_quaternion', i) in bone_curves
    assert not any("eye.R" in p for p, _ in bone_curves)      # FAP 24 is not in the stream
    assert report.keyframes == report.curves * 12


def test_scene_frame_rate_and_range_follow_the_stream():
    mesh, armature = open_rig("long")
    scene = bpy.context.scene
    bake.bake(stream_of(FRAMES[:7], fps=29.97), mesh, armature, start_frame=10)
    assert scene.render.fps == 30
    assert scene.render.fps / scene.render.fps_base == pytest.approx(29.97)
    assert (scene.frame_start, scene.frame_end) == (10, 16)


def test_rebaking_replaces_only_what_the_baker_wrote():
    mesh, armature = open_rig("long")
    theirs = bpy.data.actions.new("animator's walk")
    slot = theirs.slots.new(id_type="OBJECT", name=armature.name)
    bag = action_api.channelbag(theirs, slot)
    action_api.write_fcurve(bag, "location", 2, np.arange(1, 4.0), np.array([0.0, 0.1, 0.2]))
    armature.animation_data_create()
    armature.animation_data.action = theirs
    armature.animation_data.action_slot = slot

    first = bake.bake(stream_of(FRAMES), mesh, armature)
    assert armature.animation_data.action == theirs          # still the animator's
    assert first.placement == "nla" and any("NLA" in w for w in first.warnings)
    assert len(bag.fcurves) == 1 and action_api.baked_channelbag(armature) is not None

    second = bake.bake(stream_of([{31: 100 * i} for i in range(5)]), mesh, armature)
    ours = bpy.data.actions["FDL LongHead"]
    assert [a.name for a in bpy.data.actions if action_api.is_owned(a)] == ["FDL LongHead"]
    key_curves = curves(action_api.baked_channelbag(mesh.data.shape_keys))
    assert list(key_curves) == [('key_blocks["FAP_31_raise_l_i_eyebrow"].value', 0)]
    assert action_api.baked_channelbag(armature).fcurves.__len__() == 0
    assert second.frame_end == 5 and ours.get("fdl_faps") is not None
    assert len(bag.fcurves) == 1                                # the animator's curve survived


def test_values_beyond_a_keys_range_are_clamped_and_reported_once():
    mesh, armature = open_rig("long")
    report = bake.bake(stream_of([{19: 0}] + [{19: 2000}] * 5 + [{19: -2000}]), mesh, armature)
    assert report.clamped[19][0] == 6
    warnings = [w for w in report.warnings if "FAP 19" in w]
    assert len(warnings) == 1 and "clamped" in warnings[0]
    kb = mesh.data.shape_keys.key_blocks
    bpy.context.scene.frame_set(3)
    assert kb["FAP_19_close_t_l_eyelid_pos"].value == pytest.approx(1.0)
    assert kb["FAP_19_close_t_l_eyelid_pos_ib2"].value == pytest.approx(0.0)


def test_fap_the_rig_does_not_map_is_listed_once():
    mesh, armature = open_rig("round")
    report = bake.bake(stream_of([{29: 100 * i, 31: 50 * i} for i in range(30)]), mesh, armature)
    assert report.unmapped == [29] and report.baked == [31]
    assert sum("29 dilate_l_pupil" in w for w in report.warnings) == 1


def test_clear_removes_the_bake_and_resets_the_rig():
    mesh, armature = open_rig("round")
    bake.bake(stream_of(FRAMES), mesh, armature)
    assert bake.clear(mesh, armature)
    assert bake.baked_action(mesh) is None
    assert mesh.data.shape_keys.animation_data.action is None
    assert mesh.data.shape_keys.key_blocks["FAP_31_raise_l_i_eyebrow"].value == 0.0
    assert tuple(armature.pose.bones["jaw"].rotation_quaternion) == (1.0, 0.0, 0.0, 0.0)


def test_an_animators_action_with_the_bakers_name_is_never_touched():
    mesh, armature = open_rig("long")
    theirs = bpy.data.actions.new("FDL LongHead")
    report = bake.bake(stream_of(FRAMES[:4]), mesh, armature)
    assert report.action != "FDL LongHead" and not action_api.is_owned(theirs)
    assert bake.baked_action(mesh).name == report.action
    again = bake.bake(stream_of(FRAMES[:6]), mesh, armature)
    assert again.action == report.action and len(theirs.layers) == 0
