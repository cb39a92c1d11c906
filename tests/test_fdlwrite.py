"""Storyboards written as FDL text load back to the same entries, and saving edits keeps the
user's own Lua code (or writes a new file beside it when it cannot)."""

import shutil
from dataclasses import replace

import pytest
from fdltest import SAMPLES

from fdl_addon.engine import luasource
from fdl_addon.engine.errors import FDLScriptError
from fdl_addon.engine.fdl import load_scene
from fdl_addon.engine.fdlsave import save_storyboards
from fdl_addon.engine.fdlwrite import (
    format_expressions,
    format_eyes,
    format_head,
    format_scene,
    format_visemes,
    lua_string,
)
from fdl_addon.engine.sandbox import Sandbox
from fdl_addon.engine.storyboard import (
    ExpressionEntry,
    EyeEntry,
    HeadEntry,
    parse_expressions,
    parse_eyes,
    parse_head,
    parse_visemes,
)
from fdl_addon.engine.visemes import viseme_number

KNOWN = {"joy", "trust", "surprise", "worry", "inlove", "sleepy", "anger"}


def _run(text):
    sandbox = Sandbox()
    sandbox.run(text, "test.fdl")
    return sandbox


@pytest.fixture
def scene_dir(tmp_path):
    """A copy of the sample scenes (visemes.fdl needs no recording)."""
    target = tmp_path / "scene"
    shutil.copytree(SAMPLES, target, ignore=shutil.ignore_patterns("*.wav"))
    return target


def test_every_eye_behaviour_and_expression_round_trips_through_lua():
    scene = load_scene(SAMPLES / "visemes.fdl")
    assert {e.behaviour for e in scene.eyes} == {"default", "lookTo", "concentration", "discomfort",
                                                 "distress", "ironic", "pursuit"}
    sandbox = _run(format_expressions(scene.expressions) + "\n" + format_eyes(scene.eyes) + "\n"
                   + format_visemes(scene.visemes))
    assert parse_expressions(sandbox.get("expressions"), KNOWN, "x") == scene.expressions
    assert parse_eyes(sandbox.get("eyes"), "x") == scene.eyes
    assert parse_visemes(sandbox.get("Sentence"), viseme_number, "x") == scene.visemes


def test_strings_are_escaped_and_empty_tables_load_as_empty_lists():
    nasty = 'a "quoted" \\ back\nslash\tand ünïcode'
    sandbox = _run(f"s = {lua_string(nasty)}\n" + format_eyes([]))
    assert sandbox.get("s") == nasty
    assert sandbox.get("eyes") == []


def test_table_span_skips_strings_comments_locals_and_nested_blocks():
    source = ('-- eyes = { "in a comment" }\n'
              's = "eyes = {}"\n'
              'local function f()\n  eyes = {1}\nend\n'
              'local eyes = {2}\n'
              't = { eyes = {3} }\n'
              '--[==[ eyes = {4} ]==]\n'
              'eyes = { {"ironic", 0.5, [[ } ]]} }\n'
              'x = 1\n')
    start, end = luasource.table_span(source, "eyes")
    assert source[start:end] == 'eyes = { {"ironic", 0.5, [[ } ]]} }'
    assert luasource.table_span(source + "eyes = {}\n", "eyes") is None     # two definitions
    assert luasource.field_span('FDL = { a = "x" .. "y", b = "z" }', "FDL", "a") is None
    text = 'FDL = { a = "x", nested = { b = "q" }, b = "z" }'
    span = luasource.field_span(text, "FDL", "b")
    assert text[span[0]:span[1]] == '"z"'


def test_eye_edits_replace_the_table_in_place_and_keep_the_comments(scene_dir):
    main = scene_dir / "visemes.fdl"
    scene = load_scene(main)
    eyes = list(scene.eyes)
    eyes[1] = replace(eyes[1], direction="down", magnitude=22.5, head=False)
    eyes.append(EyeEntry("concentration", 12, params=(0.25,)))
    main_before = main.read_bytes()
    result = save_storyboards(main, eyes=eyes)
    assert result.main == main.resolve() and result.changed == [(scene_dir / "eyes.sb").resolve()]
    assert not result.created and main.read_bytes() == main_before
    text = (scene_dir / "eyes.sb").read_text()
    assert text.startswith("-- Eye storyboard: every gaze behaviour")
    assert '{"lookTo", "down", 22.5, "no", 20},' in text
    again = load_scene(main)
    assert [replace(e, index=0) for e in again.eyes] == [replace(e, index=0) for e in eyes]
    assert again.expressions == scene.expressions


def test_computed_expressions_go_to_a_new_file_and_the_original_stays(scene_dir):
    main = scene_dir / "visemes.fdl"
    original = (scene_dir / "expressions.sb").read_bytes()      # its Lua loop appends entries
    edited = [ExpressionEntry("joy", 30), ExpressionEntry("anger", 10, 0.5)]
    result = save_storyboards(main, expressions=edited)
    new_file = (scene_dir / "expressions_edited.sb").resolve()
    assert result.created == [new_file] and result.main == main.resolve()
    assert (scene_dir / "expressions.sb").read_bytes() == original
    text = main.read_text()
    assert 'expressionScript = "expressions_edited.sb",' in text
    assert text.startswith("-- The sample scene driven by a hand-written viseme script")
    assert [(e.name, e.frames, e.intensity) for e in load_scene(main).expressions] == \
        [("joy", 30, 1.0), ("anger", 10, 0.5)]


def test_inline_storyboards_are_replaced_or_appended_in_the_main_file(tmp_path):
    main = tmp_path / "inline.fdl"
    main.write_bytes(b'-- my scene\r\nFDL = { head = "none", fps = 30 }\r\n'
                     b'local n = 12 -- helper\r\nexpressions = { {"joy", n} }\r\n')
    result = save_storyboards(main, expressions=[ExpressionEntry("surprise", 7, 0.75)],
                              eyes=[EyeEntry("lookTo", 9, direction="up", magnitude=5.0, head=True)])
    assert result.changed == [main.resolve()] and not result.created
    raw = main.read_bytes()
    assert raw.startswith(b'-- my scene\r\nFDL = { head = "none", fps = 30 }\r\nlocal n = 12 -- helper\r\n')
    assert b'\r\n  {"surprise", 7, 0.75},\r\n' in raw and b"\n" not in raw.replace(b"\r\n", b"")
    scene = load_scene(main)
    assert scene.fps == 30 and scene.head == "none"
    assert [(e.name, e.frames) for e in scene.expressions] == [("surprise", 7)]
    assert [(e.behaviour, e.direction, e.head) for e in scene.eyes] == [("lookTo", "up", True)]


def test_a_computed_fdl_table_leads_to_a_new_main_file(tmp_path):
    (tmp_path / "eyes.sb").write_text('eyes = { {"ironic", 0.5, 10} }\n')
    main = tmp_path / "computed.fdl"
    main.write_text('local parts = {"eyes", ".sb"}\nFDL = { eyesScript = table.concat(parts), fps = 24 }\n'
                    'for i = 1, 2 do eyes = eyes end\n')
    before = main.read_bytes()
    # the eye file's table is plain, so eyes are edited in place ...
    assert save_storyboards(main, eyes=[EyeEntry("distress", 5, params=(0.3,))]).main == main.resolve()
    # ... but new expressions have nowhere to go in this main file except a new one beside it
    (tmp_path / "eyes.sb").write_text('local e = {}\ne[1] = {"ironic", 0.5, 10}\neyes = e\n')
    result = save_storyboards(main, expressions=[ExpressionEntry("joy", 4)],
                              eyes=[EyeEntry("ironic", 6, params=(0.2,))])
    assert result.main == (tmp_path / "computed_edited.fdl").resolve() and result.created == [result.main]
    assert main.read_bytes() == before
    scene = load_scene(result.main)
    assert scene.fps == 24 and [e.name for e in scene.expressions] == ["joy"]
    assert [(e.behaviour, e.frames) for e in scene.eyes] == [("ironic", 6)]


def test_invalid_edits_raise_one_error_and_write_nothing(scene_dir):
    main = scene_dir / "visemes.fdl"
    files = {p: p.read_bytes() for p in scene_dir.iterdir()}
    with pytest.raises(FDLScriptError, match=r"expressions entry 2: unknown expression 'glee'"):
        save_storyboards(main, expressions=[ExpressionEntry("joy", 3), ExpressionEntry("glee", 3)])
    with pytest.raises(FDLScriptError, match=r"eyes entry 1: incomplete"):
        save_storyboards(main, eyes=[EyeEntry("lookTo", 5)])
    with pytest.raises(FDLScriptError, match=r"magnitude must be between 0 and 60"):
        save_storyboards(main, eyes=[EyeEntry("lookTo", 5, direction="up", magnitude=90.0)])
    assert {p: p.read_bytes() for p in scene_dir.iterdir()} == files


def test_each_storyboard_is_saved_its_own_way_and_unchanged_ones_are_not_touched(scene_dir):
    main = scene_dir / "visemes.fdl"
    scene = load_scene(main)
    eyes_before = (scene_dir / "eyes.sb").read_bytes()
    # expressions changed (their file computes entries: a new file), eyes passed back unchanged
    result = save_storyboards(main, expressions=scene.expressions[:2], eyes=list(scene.eyes))
    assert result.created == [(scene_dir / "expressions_edited.sb").resolve()]
    assert (scene_dir / "eyes.sb").read_bytes() == eyes_before
    # now both change: the eye table is plain, so it is edited in place beside the new file
    eyes = [replace(e, frames=e.frames + 1) for e in scene.eyes]
    result = save_storyboards(main, expressions=[ExpressionEntry("joy", 9)], eyes=eyes)
    names = ("expressions_edited.sb", "eyes.sb")
    assert set(result.changed) == {(scene_dir / name).resolve() for name in names}
    assert not result.created
    again = load_scene(main)
    assert [e.frames for e in again.eyes] == [e.frames + 1 for e in scene.eyes]
    assert [(e.name, e.frames) for e in again.expressions] == [("joy", 9)]


# -- the head storyboard -----------------------------------------------------------------------
HEAD = [HeadEntry("nod", 50, degrees=10.0), HeadEntry("shake", 40, degrees=15.5),
        HeadEntry("tilt", 30, degrees=8.0, direction="left"), HeadEntry("turn", 25, degrees=12.0, direction="upright"),
        HeadEntry("still", 20), HeadEntry("idle", 10)]


def test_every_head_gesture_round_trips_through_lua():
    entries = [replace(e, index=i) for i, e in enumerate(HEAD, 1)]
    text = format_head(entries)
    assert '{"tilt", "left", 8.0, 30},' in text and '{"still", 20},' in text
    assert parse_head(_run(text).get("head"), "x") == entries


def test_head_edits_are_appended_inline_then_replaced_in_place(tmp_path):
    main = tmp_path / "h.fdl"
    main.write_text('-- keep me\nFDL = { head = "default", visemeGain = 0.8 }\neyes = { {"ironic", 0.5, 10} }\n')
    result = save_storyboards(main, head=HEAD[:2])
    assert result.changed == [main.resolve()] and not result.created
    text = main.read_text()
    assert text.startswith('-- keep me\nFDL = { head = "default", visemeGain = 0.8 }\neyes = ')
    scene = load_scene(main)
    assert [(e.gesture, e.degrees) for e in scene.gestures] == [("nod", 10.0), ("shake", 15.5)]
    assert scene.look.viseme_gain == 0.8 and [e.behaviour for e in scene.eyes] == ["ironic"]
    save_storyboards(main, head=[HeadEntry("still", 5)])
    assert main.read_text().count("head = {") == 1
    assert [(e.gesture, e.frames) for e in load_scene(main).gestures] == [("still", 5)]


def test_a_head_script_file_is_edited_in_place_or_replaced_beside_when_computed(tmp_path):
    (tmp_path / "head.sb").write_text('-- my gestures\nhead = { {"nod", 5, 20} }\n')
    main = tmp_path / "m.fdl"
    main.write_text('FDL = { headScript = "head.sb" }\n')
    result = save_storyboards(main, head=HEAD[2:4])
    assert result.changed == [(tmp_path / "head.sb").resolve()]
    assert (tmp_path / "head.sb").read_text().startswith("-- my gestures\nhead = {")
    (tmp_path / "head.sb").write_text('head = {}\nfor i = 1, 3 do head[i] = {"nod", i, 10} end\n')
    result = save_storyboards(main, head=[HeadEntry("shake", 12, degrees=4.0)])
    assert result.created == [(tmp_path / "head_edited.sb").resolve()]
    assert 'headScript = "head_edited.sb"' in main.read_text()
    assert [(e.gesture, e.degrees) for e in load_scene(main).gestures] == [("shake", 4.0)]


def test_a_whole_new_main_file_keeps_the_head_storyboard_and_the_look(tmp_path):
    (tmp_path / "mine.json").write_text('{"visemes": {"a": {"open_jaw": 100}}}')
    (tmp_path / "tables.json").write_text('{"expressions": {"calm": {"raise_l_i_eyebrow": 10}}}')
    main = tmp_path / "computed.fdl"
    main.write_text('local g = 0.5\nFDL = { expressionGain = g * 3, smoothing = 0.04, tables = "mine.json" }\n'
                    'head = {{"tilt", "right", 5, 30}}\nexpressions = {{"calm", 30}}\n')
    scene = load_scene(main)
    where = tmp_path / "computed_edited.fdl"
    where.write_text(format_scene(scene, where))
    again = load_scene(where)
    assert [(e.gesture, e.direction, e.degrees) for e in again.gestures] == [("tilt", "right", 5.0)]
    assert again.look == scene.look and again.look.expression_gain == 1.5 and again.look.smoothing == 0.04
    assert again.tables == scene.tables == [(tmp_path / "tables.json").resolve(), (tmp_path / "mine.json").resolve()]
    assert where.read_text().count("tables.json") == 0                  # found beside it, not named


def test_invalid_head_edits_write_nothing(tmp_path):
    main = tmp_path / "m.fdl"
    main.write_text('head = { {"nod", 5, 20} }\n')
    before = main.read_bytes()
    with pytest.raises(FDLScriptError, match=r"head entry 1: degrees must be between 0 and 60"):
        save_storyboards(main, head=[HeadEntry("nod", 5, degrees=75.0)])
    with pytest.raises(FDLScriptError, match=r"head entry 2: incomplete"):
        save_storyboards(main, head=[HeadEntry("still", 4), HeadEntry("tilt", 5, degrees=3.0)])
    assert main.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["m.fdl"]
