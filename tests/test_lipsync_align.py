"""Forced alignment with real PocketSphinx on espeak-ng speech made at test time; the Lip-Sync module
(jaw opens on vowels, lips shut on every p/b/m at the aligned times); the ``align`` command."""

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from fdl_addon.engine.errors import AudioError, FDLInputError
from fdl_addon.engine.fdl import run_script
from fdl_addon.engine.lipsync import LipSyncModule, TranscriptMismatchWarning, align_files
from fdl_addon.engine.lipsync.align import align
from fdl_addon.engine.lipsync.audio import read_audio
from fdl_addon.engine.lipsync.coarticulation import frame_times
from fdl_addon.engine.lipsync.pronounce import ARPABET
from fdl_addon.engine.lipsync.text import read_transcript
from fdl_addon.engine.storyboard import parse_visemes
from fdl_addon.engine.visemes import viseme_number

SAMPLES = Path(__file__).resolve().parents[1] / "sample_scenes"


def run_engine(*args):
    return subprocess.run([sys.executable, "-m", "fdl_addon.engine", *map(str, args)],
                          cwd=SAMPLES.parent, capture_output=True, text=True, timeout=120)


pytestmark = pytest.mark.skipif(not (shutil.which("espeak-ng") and shutil.which("sox")),
                                reason="needs espeak-ng and sox")


def say(tmp_path, name, text, spoken=None, voice="en-us", sox_args=()):
    """Synthesise ``spoken`` (default ``text``) to NAME.wav and write ``text`` to NAME.txt."""
    raw = tmp_path / f"{name}.raw.wav"
    subprocess.run(["espeak-ng", "-v", voice, "-w", str(raw), spoken or text], check=True)
    wav = tmp_path / f"{name}.wav"
    subprocess.run(["sox", str(raw), *sox_args, str(wav), "pad", "0.2", "0.2"], check=True)
    txt = tmp_path / f"{name}.txt"
    txt.write_text(text, encoding="utf-8")
    return wav, txt


def aligned_quietly(wav, txt):
    with warnings.catch_warnings():
        warnings.simplefilter("error", TranscriptMismatchWarning)
        return align_files(wav, txt)


def check_timeline(al):
    assert al.phones[0].start == 0 and al.phones[-1].end == pytest.approx(al.duration, abs=1e-3)
    for a, b in zip(al.phones, al.phones[1:], strict=False):
        assert a.end == pytest.approx(b.start, abs=1e-6) and a.end > a.start
    assert all(p.phoneme in ARPABET or p.phoneme == "SIL" for p in al.phones)


def test_sentence_aligns_every_word_in_order(tmp_path):
    wav, txt = say(tmp_path, "s", "Bob moved five blue boxes over the moon.")
    al = aligned_quietly(wav, txt)
    check_timeline(al)
    expected = ["Bob", "moved", "five", "blue", "boxes", "over", "the", "moon"]
    assert [w for _, w, _, _ in al.words()] == expected
    starts = [s for _, _, s, _ in al.words()]
    assert starts == sorted(starts) and starts[0] == pytest.approx(0.2, abs=0.05)


@pytest.mark.parametrize("sox_args", [("-r", "8000"), ("-r", "48000", "-c", "2", "-b", "24"),
                                      ("-r", "44100", "-e", "floating-point", "-b", "32")],
                         ids=["8k", "48k-stereo-24bit", "44k-float"])
def test_formats_align_like_16k(tmp_path, sox_args):
    text = "maybe five boxes of paper"
    ref = aligned_quietly(*say(tmp_path, "ref", text, sox_args=("-r", "16000")))
    other = aligned_quietly(*say(tmp_path, "other", text, sox_args=sox_args))
    for (_, w1, s1, e1), (_, w2, s2, e2) in zip(ref.words(), other.words(), strict=True):
        # (a stop's silent closure may or may not be taken for a pause: up to a closure apart)
        assert w1 == w2 and abs(s1 - s2) < 0.1 and abs(e1 - e2) < 0.1


def test_out_of_dictionary_words_and_numbers(tmp_path):
    wav, txt = say(tmp_path, "oov", "The zorblax has 42 FDL boxes.",
                   spoken="The zorblax has forty two F D L boxes.")
    al = aligned_quietly(wav, txt)
    words = al.words()
    assert [w for _, w, _, _ in words] == ["The", "zorblax", "has", "42", "FDL", "boxes"]
    phones_42 = [p.phoneme for p in al.phones if p.word == "42"]
    assert phones_42 == ["F", "AO", "R", "T", "IY", "T", "UW"]
    zorb = [p for p in al.phones if p.word == "zorblax"]
    assert [p.phoneme for p in zorb][:2] == ["Z", "AO"]
    assert zorb[-1].end - zorb[0].start > 0.3                   # really placed, not squeezed


def test_word_missing_from_the_audio_is_still_placed(tmp_path):
    wav, txt = say(tmp_path, "miss", "the red dog barked loudly", spoken="the dog barked loudly")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        al = align_files(wav, txt)
    assert [w for _, w, _, _ in al.words()] == ["the", "red", "dog", "barked", "loudly"]
    red = [p for p in al.phones if p.word == "red"]
    assert len(red) == 3 and all(p.end - p.start >= 0.0099 for p in red)


def test_mismatched_transcript_warns_and_still_aligns(tmp_path):
    wav, txt = say(tmp_path, "mis", "she sells sea shells by the shore every single day of the week",
                   spoken="bob moved five boxes")
    with pytest.warns(TranscriptMismatchWarning, match="does not seem to match") as caught:
        al = align_files(wav, txt)
    [message] = [str(w.message) for w in caught if w.category is TranscriptMismatchWarning]
    assert str(txt) in message and str(wav) in message
    assert len(al.words()) == 13
    check_timeline(al)


def test_chunked_alignment_matches_one_pass(tmp_path):
    text = ("Maybe the people moved. Five blue boxes of paper came over the river. "
            "Before noon the baby was happy. The music filled the room with love.")
    wav, txt = say(tmp_path, "long", text)
    audio, words = read_audio(wav), read_transcript(txt)
    whole = align(audio, words)
    chunked = align(audio, words, max_chunk=4.0)
    assert [w for _, w, _, _ in chunked.words()] == [w for _, w, _, _ in whole.words()]
    diffs = [abs(a[2] - b[2]) for a, b in zip(whole.words(), chunked.words(), strict=True)]
    assert np.median(diffs) < 0.02 and np.percentile(diffs, 90) < 0.1


def core_frames(p, times):
    inside = np.flatnonzero((times >= p.start) & (times < p.end))
    return inside if len(inside) else np.array([int(np.argmin(np.abs(times - (p.start + p.end) / 2)))])


@pytest.mark.parametrize("fps", [25, 30])
def test_sample_clip_mouth_follows_the_speech(fps):
    module = LipSyncModule(SAMPLES / "speech.wav", SAMPLES / "speech.txt")
    n = module.n_frames(fps)
    assert n == int(np.ceil(module.alignment.duration * fps - 1e-6))
    track = module.render(n, fps, 0)
    values, times = track.values, frame_times(n, fps)
    gap = -(values[:, 3] + values[:, 4])
    jaw = values[:, 2]
    phones = module.alignment.phones
    vowels = [p for p in phones if p.phoneme in ("AA", "AO", "AH", "AY", "OW", "UW", "EH")]
    bilabials = [p for p in phones if p.phoneme in ("P", "B", "M")]
    assert len(bilabials) >= 5 and len(vowels) >= 5
    for p in bilabials:
        assert gap[core_frames(p, times)].min() <= 0.0, p           # lips shut at the aligned time
    for p in vowels:
        assert jaw[core_frames(p, times)].max() > 80, p              # jaw open during the vowel
        assert gap[core_frames(p, times)].max() > 80, p
    speaking = [i for i, t in enumerate(times) if any(q.start <= t < q.end for q in vowels)]
    assert np.all(track.weight[speaking, 2] == 1.0)
    assert track.weight[0, 2] < 0.5 and track.weight[-1, 2] < 0.5   # silence around the speech
    assert np.all(track.weight[:, 18:30] == 0)                       # mouth FAPs only
    assert module._alignment is module.alignment                     # aligned once, cached
    again = module.render(n, fps, 1)
    assert np.array_equal(again.values, values)


def test_linear_blending_is_the_papers_interpolation():
    module = LipSyncModule(SAMPLES / "speech.wav", SAMPLES / "speech.txt", blending="linear")
    n = module.n_frames(25)
    track = module.render(n + 10, 25, 0)
    assert track.n_frames == n + 10
    from fdl_addon.engine.visemes import VisemeModule
    ref = VisemeModule(module.viseme_script(25)).render(n, 25, 0)
    assert np.allclose(track.values[:n], ref.values)
    with pytest.raises(FDLInputError, match="blending"):
        LipSyncModule(SAMPLES / "speech.wav", SAMPLES / "speech.txt", blending="cubic")


def test_align_command_writes_tsv_and_viseme_script(tmp_path):
    tsv, lua = tmp_path / "out.tsv", tmp_path / "out.lua"
    done = run_engine("align", SAMPLES / "speech.wav", SAMPLES / "speech.txt", "--phonemes", tsv,
                      "--visemes", lua, "--fps", "30")
    assert done.returncode == 0, done.stderr
    rows = tsv.read_text(encoding="utf-8").splitlines()
    assert rows[0] == "start\tend\tphoneme\tword"
    table = [r.split("\t") for r in rows[1:]]
    assert all(len(r) == 4 for r in table)
    assert table[0][2] == "SIL" and table[0][3] == "" and table[0][0] == "0.000"
    for a, b in zip(table, table[1:], strict=False):
        assert a[1] == b[0] and float(a[1]) > float(a[0])
    assert all(r[2] in ARPABET or r[2] == "SIL" for r in table)
    assert all(len(r[0].split(".")[1]) == 3 for r in table)
    spoken = [r[3] for r in table if r[3]]
    assert list(dict.fromkeys(spoken)) == SAMPLES.joinpath("speech.txt").read_text().strip(" .\n").split()
    entries = parse_visemes(run_script(lua).get("Sentence"), viseme_number, lua)
    duration = read_audio(SAMPLES / "speech.wav").duration
    assert sum(e.frames for e in entries) == int(np.ceil(duration * 30 - 1e-6))
    assert any(e.name == "pbm" for e in entries) and any(e.name == "fv" for e in entries)


def test_align_command_bad_input_exit_2(tmp_path):
    bad = tmp_path / "bad.wav"
    bad.write_text("not audio")
    done = run_engine("align", bad, SAMPLES / "speech.txt", "--phonemes", tmp_path / "x.tsv")
    assert done.returncode == 2 and str(bad) in done.stderr and "not a WAV" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.tsv").exists()
    done = run_engine("align", SAMPLES / "speech.wav", tmp_path / "none.txt", "--phonemes",
                      tmp_path / "x.tsv")
    assert done.returncode == 2 and "none.txt" in done.stderr
    done = run_engine("align", SAMPLES / "speech.wav", SAMPLES / "speech.txt", "--phonemes",
                      tmp_path / "no" / "x.tsv")
    assert done.returncode == 2 and "does not exist" in done.stderr


def test_module_reports_bad_audio_when_used(tmp_path):
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"")
    module = LipSyncModule(bad, SAMPLES / "speech.txt")
    with pytest.raises(AudioError, match="empty"):
        module.n_frames(25)
