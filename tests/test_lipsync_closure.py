"""Lip closures survive synchronisation: with a mouth-opening expression ("surprise", "joy") over
the speech, the FINAL stream of an FDL scene still shuts the lips at every aligned p/b/m and keeps
the lower lip on the teeth at every f/v; the pin eases in and out without a pop."""

import shutil

import numpy as np
import pytest
from fdltest import SAMPLES

from fdl_addon.engine.expressions import ExpressionModule
from fdl_addon.engine.faps import columns
from fdl_addon.engine.lipsync import LipSyncModule
from fdl_addon.engine.lipsync.coarticulation import frame_times
from fdl_addon.engine.lipsync.constraints import LIP_FAPS
from fdl_addon.engine.scene import run_fdl
from fdl_addon.engine.storyboard import ExpressionEntry
from fdl_addon.engine.sync import synchronise
from fdl_addon.engine.visemes import viseme_table

pytestmark = pytest.mark.skipif(not shutil.which("espeak-ng"), reason="needs espeak-ng")

SPEECH, TEXT = SAMPLES / "speech.wav", SAMPLES / "speech.txt"
#: (upper, lower) lip FAP pairs that meet when the lips close: mid, left and right, inner and outer.
PAIRS = ((4, 5), (8, 10), (9, 11), (51, 52), (55, 57), (56, 58))
FV_TARGET = viseme_table()[2, 4]          # raise_b_midlip of the "fv" viseme


@pytest.fixture(scope="module")
def phones():
    return LipSyncModule(SPEECH, TEXT).alignment.phones


def core(start, end, times):
    inside = np.flatnonzero((times >= start) & (times < end))
    return inside if len(inside) else np.array([int(np.argmin(np.abs(times - (start + end) / 2)))])


def gaps(values, frames):
    """Smallest opening of each upper/lower lip pair over ``frames`` (<= 0: the lips meet)."""
    return [float(-(values[frames, a - 1] + values[frames, b - 1]).min()) for a, b in PAIRS]


def scene(tmp_path, expression, blending, frames=100):
    path = tmp_path / "scene.fdl"
    path.write_text(f'FDL = {{speakSound = "{SPEECH}", speakText = "{TEXT}", blending = "{blending}"}}\n'
                    f'expressions = {{{{"{expression}", {frames}}}}}\n')
    return path


@pytest.mark.parametrize("expression", ["surprise", "joy"])
def test_final_stream_closes_at_every_bilabial(tmp_path, phones, expression):
    stream = run_fdl(scene(tmp_path, expression, "coarticulation"))
    values, times = stream.values, frame_times(stream.n_frames, stream.fps)
    bilabials = [p for p in phones if p.phoneme in ("P", "B", "M")]
    labiodentals = [p for p in phones if p.phoneme in ("F", "V")]
    assert len(bilabials) >= 5 and labiodentals
    for p in bilabials:
        assert max(gaps(values, core(p.start, p.end, times))) <= 0.0, p
    for p in labiodentals:
        assert values[core(p.start, p.end, times), 4].max() >= 0.9 * FV_TARGET, p
    # the expression really holds the mouth open where nobody speaks (3 s: after the last word)
    assert -(values[75, 3] + values[75, 4]) > 150


def test_linear_blending_keeps_its_own_lips_at_bilabials(tmp_path):
    """The paper's linear model keys each p/b/m of the viseme script at its centre (between two
    frames for a two-frame entry, so it may not shut them); under "surprise" the final lips on the
    script's pbm frames are exactly the linear mouth's own, not opened further by the expression."""
    stream = run_fdl(scene(tmp_path, "surprise", "linear"))
    module = LipSyncModule(SPEECH, TEXT, blending="linear")
    own = module.render(stream.n_frames, stream.fps, 0).values
    lips = columns(LIP_FAPS)
    frame, checked = 0, 0
    for entry in module.viseme_script(stream.fps):
        if entry.name == "pbm":
            frames = np.arange(frame, frame + entry.frames)
            assert np.allclose(stream.values[np.ix_(frames, lips)], own[np.ix_(frames, lips)], atol=0.01)
            checked += 1
        frame += entry.frames
    assert checked >= 5


def test_without_the_pin_surprise_keeps_the_lips_apart(phones):
    """The check above can fail: blending alone leaves every bilabial ajar under "surprise"."""
    module = LipSyncModule(SPEECH, TEXT)
    n = module.n_frames(25)
    mouth = module.render(n, 25, 0)
    expression = ExpressionModule([ExpressionEntry("surprise", n, 1.0, 1)]).render(n, 25)
    pinned = synchronise(n, 25, expression=expression, mouth=mouth, idle_head=False).values
    mouth.override = None
    loose = synchronise(n, 25, expression=expression, mouth=mouth, idle_head=False).values
    times = frame_times(n, 25)
    late = [p for p in phones if p.phoneme in ("P", "B", "M") and p.start > 0.5]
    assert late
    for p in late:
        frames = core(p.start, p.end, times)
        assert gaps(loose, frames)[0] > 20 and max(gaps(pinned, frames)) <= 0


@pytest.mark.parametrize("fps", [25, 30])
def test_pin_eases_in_and_out_without_a_pop(fps):
    module = LipSyncModule(SPEECH, TEXT)
    n = module.n_frames(fps)
    mouth = module.render(n, fps, 0)
    lips = columns(LIP_FAPS)
    assert np.abs(np.diff(mouth.override, axis=0)).max() <= 0.5 + 1e-9     # spread over 2+ frames
    assert np.all(mouth.override[:, [c for c in range(68) if c not in lips]] == 0)
    expression = ExpressionModule([ExpressionEntry("surprise", n, 1.0, 1)]).render(n, fps)
    final = synchronise(n, fps, expression=expression, mouth=mouth, idle_head=False).values
    # the lips move no faster per frame than the speaking mouth on its own does
    step = np.abs(np.diff(final[:, lips], axis=0)).max(axis=0)
    own = np.abs(np.diff(mouth.values[:, lips], axis=0)).max(axis=0)
    assert np.all(step <= 1.1 * own)


def test_viseme_script_scene_closes_under_surprise(tmp_path):
    path = tmp_path / "script.fdl"
    path.write_text('FDL = {output = "script"}\nexpressions = {{"surprise", 60}}\n'
                    'Sentence = {{"silence", 8}, {"a", 6}, {"pbm", 1}, {"a", 5}, {"pbm", 2}, {"o", 6},'
                    ' {"fv", 1}, {"i", 6}, {"silence", 25}}\n')
    stream = run_fdl(path)
    values = stream.values
    for frame in (14, 20, 21):                                      # the pbm frames
        assert max(gaps(values, np.array([frame]))) <= 0.0, frame
    assert values[28, 4] >= 0.9 * FV_TARGET                         # the fv frame
    assert -(values[10, 3] + values[10, 4]) > 300                   # open vowel, opened further
