"""Bring-your-own timing: Rhubarb (TSV, XML, JSON), Papagayo, Moho and Praat TextGrid files (written
by hand, see tests/data/timing/README.md) as the mouth's timing, in the engine and through FDL;
word nudges."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fdl_addon.engine.errors import FDLInputError
from fdl_addon.engine.lipsync import LipSyncModule, read_timing
from fdl_addon.engine.lipsync.coarticulation import frame_times
from fdl_addon.engine.lipsync.timeline import SIL, Alignment, Phone

DATA = Path(__file__).resolve().parent / "data" / "timing"
#: The line every file describes (README): phones with their times, words.
PHONES = [("HH", 0.20, 0.28), ("AH", 0.28, 0.36), ("L", 0.36, 0.46), ("OW", 0.46, 0.62),
          ("M", 0.70, 0.80), ("AA", 0.80, 0.98), ("M", 0.98, 1.10)]
WORDS = [("hello", 0.20, 0.62), ("mom", 0.70, 1.10)]
#: Rhubarb's cues for it: shape -> the phoneme standing for it.
RHUBARB = [("SIL", 0.0, 0.2), ("EH", 0.2, 0.36), ("L", 0.36, 0.46), ("AO", 0.46, 0.54), ("UW", 0.54, 0.62),
           ("SIL", 0.62, 0.7), ("M", 0.7, 0.8), ("AA", 0.8, 0.98), ("M", 0.98, 1.1)]


def speech(alignment: Alignment):
    return [(p.phoneme, p.start, p.end) for p in alignment.phones]


def contiguous(alignment: Alignment) -> bool:
    phones = alignment.phones
    return (phones[0].start == 0 and abs(phones[-1].end - alignment.duration) < 1e-9
            and all(abs(a.end - b.start) < 1e-9 for a, b in zip(phones, phones[1:], strict=False)))


@pytest.mark.parametrize("name, duration", [("hello_mom.xml", 1.3), ("hello_mom.json", 1.3),
                                            ("hello_mom.tsv", 1.1)])
def test_rhubarb_cues_become_their_phonemes(name, duration):
    alignment = read_timing(DATA / name)
    assert contiguous(alignment)
    assert alignment.duration == pytest.approx(duration)
    expected = RHUBARB + ([("SIL", 1.1, 1.3)] if duration > 1.1 else [])
    assert [p for p, _, _ in speech(alignment)] == [p for p, _, _ in expected]
    assert np.allclose([(s, e) for _, s, e in speech(alignment)], [(s, e) for _, s, e in expected])
    assert alignment.words() == []                     # Rhubarb knows no words


@pytest.mark.parametrize("name", ["hello_mom.TextGrid", "hello_mom_short_ipa.TextGrid"])
def test_textgrids_give_phonemes_and_words(name):
    alignment = read_timing(DATA / name)
    assert contiguous(alignment) and alignment.duration == pytest.approx(1.3)
    spoken = [x for x in speech(alignment) if x[0] != SIL]
    assert [p for p, _, _ in spoken] == [p for p, _, _ in PHONES]
    assert np.allclose([(s, e) for _, s, e in spoken], [(s, e) for _, s, e in PHONES])
    assert [(w, round(s, 3), round(e, 3)) for _, w, s, e in alignment.words()] == WORDS


def test_papagayo_project_frames_at_its_own_rate():
    alignment = read_timing(DATA / "hello_mom.pgo", fps=30)       # the .pgo says 24 fps: that wins
    assert contiguous(alignment) and alignment.duration == pytest.approx(31 / 24)
    spoken = [x for x in speech(alignment) if x[0] != SIL]
    assert [p for p, _, _ in spoken] == ["S", "EH", "L", "AO", "M", "AA", "M"]   # etc E L O MBP AI MBP
    starts = [5, 7, 9, 11, 17, 19, 24]
    assert np.allclose([s for _, s, _ in spoken], np.array(starts) / 24)
    assert spoken[3][2] == pytest.approx(16 / 24) and spoken[-1][2] == pytest.approx(27 / 24)
    assert [(w, round(s * 24), round(e * 24)) for _, w, s, e in alignment.words()] == [("hello", 5, 16),
                                                                                      ("mom", 17, 27)]


def test_moho_switches_counted_from_frame_one():
    alignment = read_timing(DATA / "hello_mom.dat", fps=24)
    spoken = [x for x in speech(alignment) if x[0] != SIL]
    assert [p for p, _, _ in spoken] == ["S", "EH", "L", "AO", "M", "AA", "M"]
    assert np.allclose([s for _, s, _ in spoken], np.array([5, 7, 9, 11, 17, 19, 24]) / 24)
    at_30 = read_timing(DATA / "hello_mom.dat", fps=30)
    assert [x for x in speech(at_30) if x[0] == "M"][0][1] == pytest.approx(17 / 30)


@pytest.mark.parametrize("name", ["hello_mom.json", "hello_mom.TextGrid", "hello_mom.pgo"])
def test_imported_timing_drives_the_mouth(name):
    """The lips shut on the bilabial mouth of every file (Rhubarb's A, Papagayo's MBP, M) and the
    jaw opens on the open vowel; the mouth lasts as long as the timing."""
    module = LipSyncModule(None, timing=DATA / name, timing_fps=24)
    n = module.n_frames(25)
    assert n == int(np.ceil(module.alignment.duration * 25))
    values, times = module.render(n, 25, 0).values, frame_times(n, 25)
    gap = -(values[:, 3] + values[:, 4])
    for p in (p for p in module.alignment.phones if p.phoneme == "M"):
        inside = np.flatnonzero((times >= p.start) & (times < p.end))
        assert gap[inside].min() <= 0.0, p
    aa = [p for p in module.alignment.phones if p.phoneme == "AA"][0]
    jaw = values[:, 2]                                   # FAP 3 open_jaw
    assert jaw[(times >= aa.start) & (times < aa.end)].max() > 100
    assert abs(jaw[times < 0.1]).max() < 0.05 * jaw.max()   # (nearly) at rest before the first cue


def test_fdl_speak_timing_with_and_without_sound(tmp_path):
    sound = tmp_path / "line.wav"
    subprocess.run(["sox", "-n", "-r", "16000", "-b", "16", str(sound), "synth", "2.0", "sine", "220"], check=True)
    (tmp_path / "line.TextGrid").write_bytes((DATA / "hello_mom.TextGrid").read_bytes())
    with_sound = tmp_path / "a.fdl"
    with_sound.write_text('FDL = {speakSound = "line.wav", speakText = "none", speakTiming = "line.TextGrid", '
                          'head = "none"}\n')
    alone = tmp_path / "b.fdl"
    alone.write_text('FDL = {speakTiming = "line.TextGrid", head = "none", output = "b"}\n')
    for fdl, frames in ((with_sound, 50), (alone, int(np.ceil(1.3 * 25)))):
        out = subprocess.run([sys.executable, "-m", "fdl_addon.engine", "run", str(fdl)], capture_output=True,
                             text=True, cwd=Path(__file__).resolve().parents[1])
        assert out.returncode == 0, out.stderr
        fap = fdl.with_suffix(".fap")
        from fdl_addon.engine.fapfile import read_fap
        stream = read_fap(fap)
        assert stream.n_frames == frames                 # the recording (2 s) or the timing (1.3 s)
        times = frame_times(stream.n_frames, stream.fps)
        m = (times >= 0.72) & (times < 0.8)
        assert (-(stream.values[m, 3] + stream.values[m, 4])).min() <= 0.0


@pytest.mark.parametrize("name, content, message, line", [
    ("bad.tsv", "0.00\tX\n0.10\tQ\n", "unknown Rhubarb mouth shape 'Q'", 2),
    ("back.tsv", "0.50\tA\n0.10\tX\n", "backwards", 2),
    ("bad.json", '{"mouthCues": [{"start": 0, "end": 0.1}]}', "needs start, end and value", None),
    ("broken.json", '{"mouthCues": [', "not valid JSON", 1),
    ("bad.xml", "<rhubarbResult><mouthCues><mouthCue start='a' end='1'>A</mouthCue></mouthCues></rhubarbResult>",
     "not a number", None),
    ("other.xml", "<svg/>", "not Rhubarb XML", None),
    ("bad.pgo", "lipsync version 1\nx.wav\n24\n10\n1\n\tv\n\tt\n\t1\n\t\tt\n\t\t0\n\t\t9\n\t\t1\n\t\t\thi 0 9 1\n"
     "\t\t\t\t0 ZZ\n", "unknown phone 'ZZ'", 14),
    ("short.pgo", "lipsync version 1\nx.wav\n24\n", "ends where the number of frames", 3),
    ("bad.dat", "MohoSwitch1\n1 rest\nseven E\n", "frames counted from 1", 3),
    ("bad.TextGrid", 'File type = "ooTextFile"\nObject class = "TextGrid"\n0\n1\n<exists>\n1\n"IntervalTier"\n'
     '"words"\n0\n1\n1\n0\n1\n"hi"\n', "no 'phones' tier", None),
    ("line.srt", "1\n00:00:00,000 --> 00:00:01,000\nhi\n", "unknown timing format '.srt'", None),
])
def test_bad_timing_files_give_one_line_naming_the_file(tmp_path, name, content, message, line):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(FDLInputError, match=message) as err:
        read_timing(path)
    assert err.value.path == str(path) and err.value.line == line
    assert "\n" not in str(err.value)


def test_bad_timing_through_the_command_line_exits_2(tmp_path):
    (tmp_path / "t.tsv").write_text("0.0\tA\nzero\tX\n")
    fdl = tmp_path / "m.fdl"
    fdl.write_text('FDL = {speakTiming = "t.tsv"}\n')
    out = subprocess.run([sys.executable, "-m", "fdl_addon.engine", "run", str(fdl)], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [f"error: {tmp_path / 't.tsv'}:2: time is not a number: 'zero'"]
    assert not fdl.with_suffix(".fap").exists()


def _line() -> Alignment:
    phones = [Phone(0.0, 0.2, SIL)] + [Phone(s, e, p, w, i) for i, (w, ws, we) in enumerate(WORDS)
                                       for p, s, e in PHONES if ws <= s < we]
    phones.insert(5, Phone(0.62, 0.70, SIL))
    phones.append(Phone(1.1, 1.3, SIL))
    return Alignment(tuple(phones), 1.3)


def test_nudged_word_moves_with_its_phones_and_keeps_order():
    line = _line()
    moved = line.nudged({1: 0.9})                       # "mom" 200 ms later: room until the end
    assert contiguous(moved)
    assert [(w, round(s, 3), round(e, 3)) for _, w, s, e in moved.words()] == [("hello", 0.2, 0.62),
                                                                               ("mom", 0.9, 1.3)]
    ms = [p for p in moved.phones if p.phoneme == "M"]
    assert [(round(p.start, 3), round(p.end, 3)) for p in ms] == [(0.9, 1.0), (1.18, 1.3)]
    early = line.nudged({1: 0.1})                       # cannot pass "hello": starts where it ends
    assert [(round(s, 3), round(e, 3)) for _, _, s, e in early.words()] == [(0.2, 0.62), (0.62, 1.02)]
    late = line.nudged({0: 0.6})                        # pushed against "mom": backs off, then squeezed
    assert [(round(s, 3), round(e, 3)) for _, _, s, e in late.words()] == [(0.28, 0.7), (0.7, 1.1)]
    assert line.nudged({7: 0.5}) is line                # an unknown word: nothing moves
    both = line.nudged({0: 0.0, 1: 0.5})
    assert [(round(s, 3), round(e, 3)) for _, _, s, e in both.words()] == [(0.0, 0.42), (0.5, 0.9)]


def test_module_applies_nudges_on_every_bake():
    module = LipSyncModule(None, timing=DATA / "hello_mom.TextGrid", nudges={1: 0.8})
    assert [round(s, 3) for _, _, s, _ in module.alignment.words()] == [0.2, 0.8]


def test_written_scene_keeps_timing_and_recognised_text(tmp_path):
    """The storyboard editor's rewrite of a scene keeps speakTiming and speakText = "none"."""
    from fdl_addon.engine.fdl import load_scene
    from fdl_addon.engine.fdlwrite import format_scene

    (tmp_path / "line.TextGrid").write_bytes((DATA / "hello_mom.TextGrid").read_bytes())
    subprocess.run(["sox", "-n", "-r", "16000", "-b", "16", str(tmp_path / "line.wav"), "synth", "1.0", "sine", "220"],
                   check=True)
    main = tmp_path / "main.fdl"
    main.write_text('FDL = {speakSound = "line.wav", speakText = "none", speakTiming = "line.TextGrid"}\n')
    copy = tmp_path / "copy.fdl"
    copy.write_text(format_scene(load_scene(main), copy))
    speech = load_scene(copy).speech
    assert (speech.sound, speech.text, speech.timing) == (tmp_path / "line.wav", None, tmp_path / "line.TextGrid")
