"""The emotional database, storyboard easing, and the synchronisation rules."""

import numpy as np
import pytest

from fdl_addon.engine.expressions import ExpressionDatabase, ExpressionModule
from fdl_addon.engine.faps import AU_RADIANS, HEAD, fap
from fdl_addon.engine.noise import head_motion
from fdl_addon.engine.storyboard import ExpressionEntry, VisemeEntry
from fdl_addon.engine.sync import CLOSED_LIDS, synchronise
from fdl_addon.engine.track import Track
from fdl_addon.engine.visemes import VisemeModule, viseme_table

PAPER_EXPRESSIONS = ["joy", "sadness", "surprise", "anger", "disgust", "fear", "trust", "tongueout",
                     "inlove", "worry", "sleepy"]


def test_database_holds_the_papers_eleven_distinct_expressions():
    db = ExpressionDatabase.load()
    vectors = [db.vector(name) for name in PAPER_EXPRESSIONS]
    assert all(np.count_nonzero(v) >= 4 for v in vectors)
    for i in range(len(vectors)):
        for j in range(i + 1, len(vectors)):
            assert np.abs(vectors[i] - vectors[j]).max() >= 100, (PAPER_EXPRESSIONS[i], PAPER_EXPRESSIONS[j])
    # a few readings any viewer expects
    assert db.vector("joy")[fap("raise_l_cornerlip").index] > 0
    assert db.vector("sadness")[fap("raise_l_cornerlip").index] < 0
    assert db.vector("surprise")[fap("raise_l_i_eyebrow").index] > 0 and db.vector("surprise")[2] > 0
    assert db.vector("anger")[fap("raise_l_i_eyebrow").index] < 0
    assert db.vector("sleepy")[fap("close_t_l_eyelid").index] > 400
    assert db.vector("tongueout")[fap("thrust_tongue_tip").index] > 0


def test_storyboard_plays_in_sequence_with_eased_transitions():
    entries = [ExpressionEntry("joy", 50), ExpressionEntry("sadness", 50, 0.5)]
    track = ExpressionModule(entries).render(120, 25.0)
    corner = track.values[:, fap("raise_l_cornerlip").index]
    db = ExpressionDatabase.load()
    joy, sad = db.vector("joy")[11], db.vector("sadness")[11] * 0.5
    assert corner[0] == pytest.approx(0, abs=0.05 * joy)          # eases in from neutral
    assert corner[25] == pytest.approx(joy)                         # full pose mid-entry
    assert corner[75] == pytest.approx(sad)                         # intensity scales
    assert corner[110] == 0 and track.weight[110].max() == 0        # after the storyboard: undriven
    steps = np.abs(np.diff(corner))
    assert steps.max() < 0.2 * abs(joy - sad)                       # no jumps
    assert np.argmax(steps) in range(44, 56)                        # the cross-fade sits at the boundary


def _track(n, values: dict, weight=1.0):
    t = Track.empty(n)
    for number, value in values.items():
        t.values[:, number - 1] = value
        t.weight[:, number - 1] = weight
    return t


def test_mouth_is_expression_plus_three_visemes_over_four():
    e = _track(10, {3: 100.0, 12: 80.0})
    v = _track(10, {3: 300.0, 5: -200.0})
    out = synchronise(10, 25, expression=e, mouth=v, idle_head=False)
    assert out.column(3)[0] == pytest.approx((100 + 3 * 300) / 4)
    assert out.column(12)[0] == pytest.approx(80.0)                 # only the expression drives it
    assert out.column(5)[0] == pytest.approx(-200.0)                # only speech drives it


def test_mouth_returns_to_the_expression_in_speech_pauses():
    e = _track(10, {3: 100.0})
    v = _track(10, {3: 300.0}, weight=0.0)
    v.weight[:5, 2] = 1.0
    out = synchronise(10, 25, expression=e, mouth=v, idle_head=False)
    assert out.column(3)[2] == pytest.approx(250.0) and out.column(3)[8] == pytest.approx(100.0)


def test_eyelids_are_a_quarter_eyes_three_quarters_expression_and_blinks_close():
    e = _track(6, {19: 400.0, 21: 100.0})
    y = _track(6, {19: -200.0, 21: 40.0, 23: 5000.0})
    y.blink = np.array([0, 0, 0, 1.0, 0.5, 0])
    out = synchronise(6, 25, expression=e, eyes=y, idle_head=False)
    assert out.column(19)[0] == pytest.approx(0.75 * 400 + 0.25 * -200)
    assert out.column(21)[0] == pytest.approx(0.75 * 100 + 0.25 * 40)
    assert out.column(23)[0] == 5000.0
    assert out.column(19)[3] == pytest.approx(CLOSED_LIDS[19]) and out.column(21)[3] == pytest.approx(CLOSED_LIDS[21])
    assert out.column(19)[4] == pytest.approx((250 + CLOSED_LIDS[19]) / 2)


def test_head_keeps_eye_behaviour_motion_else_idle_noise():
    n = 250
    y = _track(n, {49: 20000.0}, weight=0.0)
    y.weight[100:150, 48] = 1.0
    out = synchronise(n, 25, eyes=y, seed=4)
    yaw = out.column(49)
    assert np.all(yaw[100:150] == 20000.0)
    idle = yaw[:100]
    assert np.abs(idle).max() > 100                                  # the head is never dead still
    assert np.abs(idle).max() <= np.radians(2.0) / AU_RADIANS        # but subtle (within 2 degrees)
    assert np.abs(np.diff(idle, 2)).max() < 50                       # and smooth
    quiet = synchronise(n, 25, eyes=y, idle_head=False)
    assert np.all(quiet.column(49)[:100] == 0)


def test_idle_noise_is_deterministic_per_seed_and_axes_differ():
    a, b, c = head_motion(500, 25, 1), head_motion(500, 25, 1), head_motion(500, 25, 2)
    for n in HEAD:
        assert np.array_equal(a[n], b[n]) and not np.allclose(a[n], c[n])
    assert np.corrcoef(a[48], a[49])[0, 1] < 0.9


def test_viseme_script_interpolates_linearly_between_viseme_centres():
    entries = [VisemeEntry("silence", 0, 5), VisemeEntry("a", 10, 5), VisemeEntry("pbm", 1, 5)]
    track = VisemeModule(entries).render(15, 25.0)
    jaw = track.values[:, 2]
    table = viseme_table()
    assert jaw[2] == pytest.approx(0) and jaw[7] == pytest.approx(table[10, 2])
    assert jaw[12] == pytest.approx(table[1, 2])
    assert jaw[4] == pytest.approx(table[10, 2] * 2 / 5)              # linear in between


def test_idle_noise_continues_across_chunks():
    whole = head_motion(800, 25, 5)
    first, second = head_motion(300, 25, 5), head_motion(500, 25, 5, start=300)
    for n in HEAD:
        assert np.allclose(np.concatenate([first[n], second[n]]), whole[n])


def test_override_pins_lip_closure_against_an_open_expression():
    e = _track(4, {5: -330.0, 4: -60.0})
    v = _track(4, {5: 40.0, 4: 40.0})
    v.override = np.zeros((4, 68))
    v.override[2, [3, 4]] = 1.0
    out = synchronise(4, 25, expression=e, mouth=v, idle_head=False)
    assert out.column(5)[0] == pytest.approx((-330 + 3 * 40) / 4)
    assert out.column(5)[2] == pytest.approx(40.0) and out.column(4)[2] == pytest.approx(40.0)


def test_linear_viseme_script_still_closes_a_two_frame_bilabial_under_surprise():
    entries = [VisemeEntry("a", 10, 6), VisemeEntry("pbm", 1, 2), VisemeEntry("a", 10, 6)]
    mouth = VisemeModule(entries).render(14, 25.0)
    surprise = ExpressionModule([ExpressionEntry("surprise", 14)]).render(14, 25.0)
    out = synchronise(14, 25, expression=surprise, mouth=mouth, idle_head=False)
    for frame in (6, 7):
        assert out.column(4)[frame] + out.column(5)[frame] >= 0          # inner lips meet
        assert out.column(51)[frame] + out.column(52)[frame] >= 0        # outer lips meet
    assert out.column(4)[2] + out.column(5)[2] < -100                    # and open on the vowel
