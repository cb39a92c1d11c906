"""Controls for the look: viseme and expression gain, the mouth share while speaking, smoothing,
per-render overrides, and viseme/expression tables beside the FDL instead of the package's."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fdltest import run_engine

from fdl_addon.engine.errors import FDLInputError, FDLScriptError
from fdl_addon.engine.fapfile import read_fap
from fdl_addon.engine.fdl import load_scene
from fdl_addon.engine.look import Look
from fdl_addon.engine.scene import render_scene, run_fdl

SENTENCE = 'Sentence = { {"silence", 5}, {"a", 9}, {"pbm", 3}, {"o", 9}, {"silence", 10} }\n'
JAW, TOP_LIP, BROW = 2, 3, 30                # columns of open_jaw, lower_t_midlip, raise_l_i_eyebrow
A_FRAME, PBM_FRAME, O_FRAME = 9, 15, 21       # centres of "a", "pbm" and "o"
BUNDLED = json.loads((__import__("fdl_addon.engine.fapdata", fromlist=["DATA_DIR"]).DATA_DIR
                      / "visemes.json").read_text())["visemes"]


def _scene(write_file, name="s.fdl", fields="", expressions=None, blending="linear"):
    text = f'FDL = {{ head = "none", blending = "{blending}", {fields} }}\n' + SENTENCE
    if expressions:
        text += f"expressions = {expressions}\n"
    return write_file(name, text)


def test_default_look_is_the_papers_mix(write_file):
    scene = load_scene(_scene(write_file))
    assert scene.look == Look() and scene.look.viseme_share == 0.75
    mouth = run_fdl(_scene(write_file, "m.fdl")).values
    face = run_fdl(write_file("e.fdl", 'FDL = { head = "none" }\nexpressions = { {"joy", 36} }\n')).values
    both = run_fdl(_scene(write_file, "b.fdl", expressions='{ {"joy", 36} }')).values
    f = A_FRAME                                  # mid-speech: F = (E + 3V) / 4
    assert both[f, JAW] == pytest.approx((face[f, JAW] + 3 * mouth[f, JAW]) / 4, abs=1e-6)


def test_viseme_share_sets_the_mouth_mix_while_speaking(write_file):
    mouth = run_fdl(_scene(write_file, "m.fdl")).values
    face = run_fdl(write_file("e.fdl", 'FDL = { head = "none" }\nexpressions = { {"joy", 36} }\n')).values
    half = run_fdl(_scene(write_file, "h.fdl", "visemeShare = 0.5,", '{ {"joy", 36} }')).values
    f = A_FRAME
    for col in (JAW, 5, 11):                     # open_jaw, stretch_l_cornerlip, raise_l_cornerlip
        assert half[f, col] == pytest.approx(0.5 * face[f, col] + 0.5 * mouth[f, col], abs=1e-6)
    assert half[f, 5] != pytest.approx(mouth[f, 5])          # the smile does reach the mix


def test_viseme_gain_scales_the_mouth_but_closures_stay_shut(write_file):
    plain = run_fdl(_scene(write_file, "p.fdl")).values
    soft = run_fdl(_scene(write_file, "g.fdl", "visemeGain = 0.5,")).values
    assert plain[A_FRAME, JAW] == pytest.approx(BUNDLED["a"]["open_jaw"], rel=0.05)
    assert soft[A_FRAME, JAW] == pytest.approx(0.5 * plain[A_FRAME, JAW], abs=1.0)
    assert soft[O_FRAME, JAW] == pytest.approx(0.5 * plain[O_FRAME, JAW], abs=1.0)
    # the lips still meet at "pbm": the top lip comes down as far as without the gain
    assert soft[PBM_FRAME, TOP_LIP] == pytest.approx(plain[PBM_FRAME, TOP_LIP], abs=1.0)
    assert plain[PBM_FRAME, TOP_LIP] > 30


def test_expression_gain_scales_the_expression(write_file):
    path = write_file("e.fdl", 'FDL = { head = "none", expressionGain = 1.5 }\nexpressions = { {"surprise", 50} }\n')
    strong = run_fdl(path).values
    plain = render_scene(load_scene(path), look=Look()).values      # a per-render override
    assert abs(plain[25, BROW]) > 100
    assert strong[25, BROW] == pytest.approx(1.5 * plain[25, BROW], abs=1.0)


def test_smoothing_softens_the_mouth_and_keeps_closures(write_file):
    plain = run_fdl(_scene(write_file, "p.fdl")).values
    smooth = run_fdl(_scene(write_file, "s.fdl", "smoothing = 0.08,")).values
    steps = lambda v: np.abs(np.diff(v[:, JAW])).max()           # noqa: E731
    assert steps(smooth) < 0.7 * steps(plain)
    assert smooth[PBM_FRAME, TOP_LIP] == pytest.approx(plain[PBM_FRAME, TOP_LIP], abs=1.0)


def test_command_line_look_options_override_the_scene(write_file, tmp_path):
    path = _scene(write_file, "c.fdl", "visemeGain = 0.5,")
    assert run_engine("run", path, "-o", tmp_path / "a.fap", "--viseme-gain", 1.0).returncode == 0
    assert run_engine("run", path, "-o", tmp_path / "b.fap").returncode == 0
    a, b = read_fap(tmp_path / "a.fap"), read_fap(tmp_path / "b.fap")
    assert a.column(3)[A_FRAME] == pytest.approx(2 * b.column(3)[A_FRAME], abs=2)
    bad = run_engine("run", path, "-o", tmp_path / "c.fap", "--viseme-share", 1.5)
    assert bad.returncode == 2 and "visemeShare" in bad.stderr and len(bad.stderr.splitlines()) == 1
    assert not (tmp_path / "c.fap").exists()


@pytest.mark.parametrize("field", ["visemeGain = 2.5", "smoothing = -1", "visemeShare = 0/0",
                                   'expressionGain = "lots"'])
def test_bad_look_fields_name_the_file(write_file, field):
    path = write_file("bad.fdl", f"FDL = {{ {field} }}\n" + SENTENCE)
    with pytest.raises(FDLScriptError) as err:
        load_scene(path)
    assert "bad.fdl" in str(err.value) and field.split()[0] in str(err.value)


def test_tables_beside_the_fdl_override_visemes_and_expressions(write_file, tmp_path):
    sub = tmp_path / "shot"
    sub.mkdir()
    scene = sub / "s.fdl"
    scene.write_text('FDL = { head = "none", blending = "linear" }\n' + SENTENCE
                     + 'expressions = { {"joy", 36} }\n', encoding="utf-8")
    before = run_fdl(scene).values
    (sub / "tables.json").write_text(json.dumps({
        "visemes": {"a": {**BUNDLED["a"], "open_jaw": 300}, "o": {**BUNDLED["o"], "open_jaw": 250}},
        "expressions": {"joy": {"raise_l_i_eyebrow": 200}}}), encoding="utf-8")
    (sub / "s.tables.json").write_text(json.dumps({"visemes": {"o": {**BUNDLED["o"], "open_jaw": 100}}}),
                                       encoding="utf-8")
    after = run_fdl(scene).values
    assert before[A_FRAME, JAW] > 450
    # the project's joy moves no mouth FAP, so the speech mouth passes through whole
    assert after[A_FRAME, JAW] == pytest.approx(300, abs=1)
    assert after[O_FRAME, JAW] == pytest.approx(100, abs=1)                 # the scene's file wins
    assert after[18, BROW] == pytest.approx(200, abs=1)                     # the project's joy
    assert before[18, BROW] != pytest.approx(200, abs=1)


def test_the_tables_field_names_more_files_and_bad_tables_name_their_file(write_file, tmp_path):
    write_file("mine.json", json.dumps({"visemes": {"aa": {"open_jaw": 123}}}))
    v = run_fdl(_scene(write_file, "t.fdl", 'tables = "mine.json",')).values
    assert v[A_FRAME, JAW] == pytest.approx(123, abs=2)
    write_file("broken.json", json.dumps({"visemes": {"aah": {"open_jaw": 1}}}))
    path = _scene(write_file, "u.fdl", 'tables = {"broken.json"},')
    with pytest.raises(FDLInputError) as err:
        run_fdl(path)
    assert "broken.json" in str(err.value) and "unknown viseme 'aah'" in str(err.value)
    result = run_engine("run", path, "-o", tmp_path / "u.fap")
    assert result.returncode == 2 and "broken.json" in result.stderr and not (tmp_path / "u.fap").exists()
    write_file("lines.json", '{"visemes": {"a": {"open_jaw": 1,}}}\n')
    with pytest.raises(FDLInputError) as err:
        run_fdl(_scene(write_file, "v.fdl", 'tables = "lines.json",'))
    assert "lines.json:1" in str(err.value)
    with pytest.raises(FDLScriptError, match="file not found: nothere.json"):
        load_scene(_scene(write_file, "w.fdl", 'tables = "nothere.json",'))
