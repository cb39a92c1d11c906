"""Loading FDL scenes written as in the paper, and the errors for bad ones."""

import pytest

from fdl_addon.engine.errors import FDLScriptError
from fdl_addon.engine.fdl import load_scene

PAPER_MAIN = """FDL = {
speakSound = "none",
speakText = "none",
expressionScript = "expressions.sb",
head = "default",
eyesScript = "eyes.sb",
output = "animation",
}
"""
PAPER_EXPRESSIONS = """expressions = {
{"joy", 100}, {"sadness", 100}, {"surprise", 100}, {"anger", 50}, {"disgust", 50}, {"fear",100},
{"trust",100}, {"tongueout", 100}, {"inlove", 100}, {"worry",100}, {"sleepy", 100},
}
"""
PAPER_EYES = """eyes = {
{"lookTo","left",17.0,"yes",50},
{"lookTo", "upleft",10.0,"yes",150},
{"lookTo", "up",15.0,"no", 150},
{"lookTo", "upright", 7.0, "yes", 50},
{"lookTo", "right",15.0,"yes", 50},
{"lookTo", "downright",12.0, "no",50},
{"lookTo", "down",12.0,"yes",50},
{"lookTo", "downleft",12.0,"yes",50},
{"default", "talking", 0.9, 500},
{"concentration", 0.01,50},
{"discomfort", 0.99, 0.6,500},
{"distress", 0.5,400},
{"ironic", 0.5,50},
{"pursuit","right",17.0,"yes",50},
}
"""


@pytest.fixture
def paper_scene(write_file):
    write_file("expressions.sb", PAPER_EXPRESSIONS)
    write_file("eyes.sb", PAPER_EYES)
    return write_file("main.fdl", PAPER_MAIN)


def test_the_papers_scripts_load_as_written(paper_scene):
    scene = load_scene(paper_scene)
    assert scene.speech is None and scene.visemes is None
    assert [e.name for e in scene.expressions][:3] == ["joy", "sadness", "surprise"]
    assert len(scene.expressions) == 11 and scene.expressions[3].frames == 50
    assert len(scene.eyes) == 14
    first = scene.eyes[0]
    assert (first.behaviour, first.direction, first.magnitude, first.head, first.frames) == \
        ("lookTo", "left", 17.0, True, 50)
    assert scene.eyes[8].mode == "talking" and scene.eyes[8].params == (0.9,)
    assert scene.eyes[10].params == (0.99, 0.6)
    assert scene.output == paper_scene.parent / "animation.fap"


def test_viseme_script_and_inline_storyboards(write_file):
    write_file("sentence.fdl", 'Sentence = {\n{"silence",11},\n{"a",6},\n{"kg",1},\n{"o",1},\n{"nl",3},\n'
                               '{"sz",3},\n{"silence",27},\n}\n')
    main = write_file("main.fdl", 'FDL = {visemeScript = "sentence.fdl", output = "out/x.fap", fps = 30}\n'
                                  'expressions = {{"joy", 20}}\n')
    scene = load_scene(main)
    assert [(v.name, v.viseme, v.frames) for v in scene.visemes][:3] == [("silence", 0, 11), ("a", 10, 6),
                                                                          ("kg", 5, 1)]
    assert scene.expressions[0].name == "joy" and scene.fps == 30
    assert scene.output.name == "x.fap"


@pytest.mark.parametrize("storyboard, message", [
    ('expressions = {{"joy", 10}, {"smug", 10}}', 'expressions entry 2: unknown expression \'smug\''),
    ('expressions = {{"joy", 0}}', "entry 1: duration must be positive"),
    ('expressions = {{"joy", -5}}', "entry 1: duration must be positive"),
    ('expressions = {{"joy", "ten"}}', "entry 1: duration must be a number of frames"),
    ('expressions = {{"joy", 10, 7}}', "entry 1: intensity must be between 0 and 2"),
    ('expressions = {"joy", 10}', "entry 1: must be a list"),
])
def test_bad_expression_entries_name_file_and_index(write_file, storyboard, message):
    sb = write_file("expressions.sb", storyboard)
    main = write_file("main.fdl", 'FDL = {expressionScript = "expressions.sb"}')
    with pytest.raises(FDLScriptError) as info:
        load_scene(main)
    assert str(info.value).startswith(str(sb))
    assert message in str(info.value)


@pytest.mark.parametrize("entry, message", [
    ('{"lookTo", "sideways", 10, "no", 5}', "direction must be one of"),
    ('{"lookTo", "left", "far", "no", 5}', "magnitude must be a number"),
    ('{"lookTo", "left", 10, "maybe", 5}', 'head must be "yes" or "no"'),
    ('{"lookTo", "left", 10, "no"}', "lookTo takes 4 arguments"),
    ('{"default", "sleeping", 0.5, 10}', "mode must be one of"),
    ('{"wink", 10}', "unknown eye behaviour 'wink'"),
    ('{"pursuit", "up", 5, "yes", 0}', "duration must be positive"),
])
def test_bad_eye_entries_name_the_entry(write_file, entry, message):
    write_file("eyes.sb", f'eyes = {{{{"default", "listening", 0.5, 10}}, {entry}}}')
    main = write_file("main.fdl", 'FDL = {eyesScript = "eyes.sb"}')
    with pytest.raises(FDLScriptError, match="eyes entry 2") as info:
        load_scene(main)
    assert message in str(info.value)


def test_bad_viseme_and_main_fields(write_file):
    write_file("s.fdl", 'Sentence = {{"silence", 3}, {"zz", 2}}')
    with pytest.raises(FDLScriptError, match="Sentence entry 2: unknown viseme 'zz'"):
        load_scene(write_file("m1.fdl", 'FDL = {visemeScript = "s.fdl"}'))
    with pytest.raises(FDLScriptError, match="did you mean 'eyesScript'"):
        load_scene(write_file("m2.fdl", 'FDL = {eyeScript = "eyes.sb"}'))
    with pytest.raises(FDLScriptError, match="file not found: nowhere.sb"):
        load_scene(write_file("m3.fdl", 'FDL = {expressionScript = "nowhere.sb"}'))
    with pytest.raises(FDLScriptError, match="speakText needs a speakSound"):
        write_file("a.txt", "hello")
        load_scene(write_file("m4.fdl", 'FDL = {speakSound = "none", speakText = "a.txt"}'))
    with pytest.raises(FDLScriptError, match="no 'FDL"):
        load_scene(write_file("m5.fdl", "x = 1"))
    with pytest.raises(FDLScriptError) as info:
        load_scene(write_file("m6.fdl", "FDL = {\n  output = 'a',\n  fps = 25\n  head = 'default'}"))
    assert info.value.line == 4


def test_extra_expression_database(write_file):
    write_file("mine.json", '{"expressions": {"smug": {"raise_l_cornerlip": 200}}}')
    write_file("e.sb", 'expressions = {{"smug", 10}, {"joy", 10}}')
    scene = load_scene(write_file("m.fdl", 'FDL = {expressionScript = "e.sb", expressionDatabase = "mine.json"}'))
    assert [e.name for e in scene.expressions] == ["smug", "joy"]
