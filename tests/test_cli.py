"""The engine's command line: run, info and the error conventions."""

import json
import shutil

from fdltest import INTEROP, SAMPLES, run_engine

from fdl_addon.engine.fapfile import read_fap_file


def _copy_sample(tmp_path):
    for f in SAMPLES.iterdir():
        if f.is_file():
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def test_run_writes_the_fdl_output_beside_the_scene_and_reads_back(tmp_path):
    scene = _copy_sample(tmp_path) / "visemes.fdl"
    result = run_engine("run", scene)
    assert result.returncode == 0, result.stderr
    out = tmp_path / "visemes.fap"
    parsed = read_fap_file(out)
    assert parsed.stream.fps == 25 and parsed.stream.n_frames > 100
    animated = set(parsed.stream.animated())
    assert {3, 5, 19, 23, 31, 48, 49} <= animated           # mouth, lids, eyes, brows, head
    again = tmp_path / "again.fap"
    assert run_engine("run", scene, "-o", again).returncode == 0
    assert again.read_text().splitlines()[1:] == out.read_text().splitlines()[1:]   # deterministic


def test_run_options_fps_and_seed(tmp_path):
    scene = _copy_sample(tmp_path) / "visemes.fdl"
    assert run_engine("run", scene, "-o", tmp_path / "a.fap", "--fps", 50, "--seed", 3).returncode == 0
    assert run_engine("run", scene, "-o", tmp_path / "b.fap", "--seed", 4).returncode == 0
    a, b = read_fap_file(tmp_path / "a.fap").stream, read_fap_file(tmp_path / "b.fap").stream
    assert a.fps == 50 and abs(a.n_frames - 2 * b.n_frames) <= 1
    assert not (a.resample(25).column(49)[:50] == b.column(49)[:50]).all()


def test_info_json_describes_any_fap_file():
    result = run_engine("info", INTEROP / "vreng_eyes.fap", "--json")
    assert result.returncode == 0
    info = json.loads(result.stdout)
    assert info["version"] == "2.0" and info["fps"] == 2 and info["frames"] == 52
    assert info["animated"] == sorted(info["animated"]) and 23 in info["animated"]
    text = run_engine("info", INTEROP / "xface_joy.fap")
    assert text.returncode == 0 and "108 frames at 25 fps" in text.stdout and "open_jaw" in text.stdout


def test_bad_input_is_one_line_and_exit_code_2(tmp_path):
    broken = tmp_path / "broken.fap"
    broken.write_text("2.1 x 25 1\n0 0 1\n")
    result = run_engine("info", broken)
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "broken.fap:2" in result.stderr
    missing = run_engine("run", tmp_path / "nope.fdl")
    assert missing.returncode == 2 and "nope.fdl" in missing.stderr and "Traceback" not in missing.stderr
    bad = tmp_path / "bad.fdl"
    bad.write_text('FDL = {output = "x"}\nexpressions = {{"joy", 10}, {"smirk", 5}}\n')
    result = run_engine("run", bad)
    assert result.returncode == 2 and "expressions entry 2" in result.stderr
    assert not (tmp_path / "x.fap").exists()
