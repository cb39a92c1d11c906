"""Eye Behaviour module: exact gaze cases (lookTo in every direction), pursuit, head follow with VOR,
the Track contract for synchronisation, determinism, chunked generation and bad entries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fdl_addon.engine.errors import FDLScriptError
from fdl_addon.engine.eyes import EyeGenerator, EyeModule
from fdl_addon.engine.storyboard import DIRECTION_ANGLES, EyeEntry, parse_eyes

AU_PER_DEG = math.pi / 180.0 / 1e-5          # 1745.33 AU per degree
YAW_L, YAW_R, PITCH_L, PITCH_R = 22, 23, 24, 25  # 0-based columns of FAPs 23-26
HEAD_PITCH, HEAD_YAW, HEAD_ROLL = 47, 48, 49

PAPER_EYES = [["lookTo", "left", 17.0, "yes", 50], ["lookTo", "upleft", 10.0, "yes", 150],
              ["lookTo", "up", 15.0, "no", 150], ["lookTo", "upright", 7.0, "yes", 50],
              ["lookTo", "right", 15.0, "yes", 50], ["lookTo", "downright", 12.0, "no", 50],
              ["lookTo", "down", 12.0, "yes", 50], ["lookTo", "downleft", 12.0, "yes", 50],
              ["default", "talking", 0.9, 500], ["concentration", 0.01, 50],
              ["discomfort", 0.99, 0.6, 500], ["distress", 0.5, 400], ["ironic", 0.5, 50]]


def module(raw, talking=False) -> EyeModule:
    return EyeModule(parse_eyes(raw, "test.fdl"), talking=talking)


def render(raw, fps=25, seed=3, extra=0, talking=False):
    m = module(raw, talking)
    return m.render(m.n_frames(fps) + extra, fps, seed)


@pytest.mark.parametrize("direction", list(DIRECTION_ANGLES))
@pytest.mark.parametrize("fps", [25, 60])
def test_look_to_holds_the_exact_angle_in_every_direction(direction, fps):
    track = render([["lookTo", direction, 15, "no", 50]], fps=fps)
    angle = math.radians(DIRECTION_ANGLES[direction])
    yaw = 15 * math.cos(angle) * AU_PER_DEG            # + face's own left
    pitch = -15 * math.sin(angle) * AU_PER_DEG         # + down, so up is negative
    hold = track.values[int(0.1 * fps):50]             # after the quick saccade (61 ms)
    tol = 0.3 * AU_PER_DEG                             # fixational micro-motion only
    for col, want in ((YAW_L, yaw), (YAW_R, yaw), (PITCH_L, pitch), (PITCH_R, pitch)):
        assert np.abs(hold[:, col] - want).max() < tol, (direction, col)
    assert np.array_equal(hold[:, YAW_L], hold[:, YAW_R])
    assert not track.weight[:, HEAD_YAW].any()         # head "no": idle noise keeps the head
    assert np.ptp(hold[:, YAW_L]) > 0                  # never dead still


def test_look_left_15_is_26180_au():
    track = render([["lookTo", "left", 15, "no", 50]])
    assert abs(np.median(track.values[5:50, YAW_L]) - 26180) < 200
    assert abs(np.median(track.values[5:50, YAW_R]) - 26180) < 200
    assert abs(np.median(track.values[5:50, PITCH_L])) < 200


def test_look_to_with_head_lands_the_gaze_and_counter_rotates_the_eyes():
    fps = 100
    track = render([["lookTo", "left", 30, "yes", 200]], fps=fps)
    eye = track.values[:, YAW_L] / AU_PER_DEG
    head = track.values[:, HEAD_YAW] / AU_PER_DEG
    gaze = eye + head
    # the eyes lead: 30 ms in, the eyes are well on their way and the head has not started
    assert eye[3] > 10 and abs(head[3]) < 0.05
    # from the end of the saccade the gaze stays on target while the head arrives (VOR)
    assert np.abs(gaze[12:200] - 30).max() < 0.35
    assert eye[12] > 25 and 10 < eye[150] < 20 and 10 < head[150] < 20
    assert np.all(np.diff(head[:150]) >= -1e-9)       # the head turns steadily toward the target
    w = track.weight[:, HEAD_YAW]
    assert w[0] == 0 and w[100] == 1.0 and np.abs(np.diff(w)).max() < 0.1   # a smooth ramp


def test_head_returns_and_releases_after_a_head_behaviour():
    fps = 25
    track = render([["lookTo", "right", 20, "yes", 50], ["lookTo", "up", 10, "no", 100]], fps=fps)
    w = track.weight[:, HEAD_YAW]
    assert w[40] == 1.0 and w[-1] == 0.0
    assert np.abs(np.diff(w)).max() < 0.35
    assert np.abs(track.values[-20:, HEAD_YAW]).max() < 1e-6
    # once the head is back the eyes hold the new target exactly
    assert np.abs(track.values[-20:, PITCH_L] / AU_PER_DEG + 10).max() < 0.3
    assert np.abs(track.values[-20:, YAW_L] / AU_PER_DEG).max() < 0.3


def test_pursuit_is_smooth_slow_and_continues_from_where_the_eyes_are():
    fps = 50
    gen = EyeGenerator(fps, seed=1)
    a = gen.generate(EyeEntry("pursuit", 100, direction="right", magnitude=17.0, head=False))
    mid = gen.state
    b = gen.generate(EyeEntry("pursuit", 100, direction="up", magnitude=10.0, head=False))
    yaw = np.concatenate([a.yaw, b.yaw]) / AU_PER_DEG
    pitch = np.concatenate([a.pitch, b.pitch]) / AU_PER_DEG
    assert abs(mid.gaze_yaw + 17) < 0.3 and abs(mid.gaze_pitch) < 0.3       # reached the target
    speed = np.hypot(np.diff(yaw), np.diff(pitch)) * fps
    assert speed.max() < 60.0                 # pursuit speed, far below a saccade's 400+ deg/s
    # the second pursuit starts from the first's end, not from the centre, and moves to its own
    # absolute target (10 degrees up)
    assert np.hypot(yaw[100] + 17, pitch[100]) < 0.5
    assert np.hypot(yaw[-1], pitch[-1] + 10) < 0.3
    # straight from target to target: the closest approach to the centre is 17*10/sqrt(17^2+10^2)
    assert np.hypot(yaw[100:], pitch[100:]).min() > 8.2


def test_pursuit_with_head_shares_the_motion_and_keeps_the_target():
    track = render([["pursuit", "left", 20, "yes", 100]], fps=25)
    eye, head = track.values[:, YAW_L] / AU_PER_DEG, track.values[:, HEAD_YAW] / AU_PER_DEG
    assert head[-1] > 5 and abs(eye[-1] + head[-1] - 20) < 0.3
    assert track.weight[60, HEAD_YAW] == 1.0


def test_paper_storyboard_contract_for_synchronisation():
    m = module(PAPER_EYES)
    n = m.n_frames(25)
    assert n == sum(e[-1] for e in PAPER_EYES)
    track = m.render(n + 100, 25, seed=7)
    eye_cols = list(range(18, 26))
    assert np.all(track.weight[:n, eye_cols] == 1.0) and np.all(track.weight[n:, eye_cols] == 0.0)
    assert track.blink is not None and track.blink.min() >= 0 and track.blink.max() <= 1
    assert track.blink[:n].max() > 0.6 and not track.blink[n:].any()
    # everything else is undriven; the head is driven only where a behaviour moves it
    others = [c for c in range(68) if c not in eye_cols + [HEAD_PITCH, HEAD_YAW, HEAD_ROLL]]
    assert not track.weight[:, others].any() and not track.values[:, others].any()
    head_w = track.weight[:, HEAD_YAW]
    start_default = sum(e[-1] for e in PAPER_EYES[:8])
    assert head_w[25] == 1.0 and head_w[start_default + 100:start_default + 500].max() == 0.0
    assert head_w[start_default + 520] > 0           # concentration lowers the head
    assert np.abs(np.diff(head_w)).max() < 0.35
    # after the storyboard the eyes and head settle at the primary position
    assert np.abs(track.values[-10:, [YAW_L, PITCH_L, HEAD_PITCH, HEAD_YAW]]).max() < 0.3 * AU_PER_DEG
    # short renders cut the storyboard
    assert m.render(60, 25, seed=7).n_frames == 60


def test_render_is_deterministic_for_a_seed():
    a = render(PAPER_EYES, seed=11)
    b = render(PAPER_EYES, seed=11)
    c = render(PAPER_EYES, seed=12)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.blink, b.blink)
    assert not np.array_equal(a.values, c.values)


def test_chunked_generation_equals_one_shot():
    entry = EyeEntry("default", 900, mode="talking", params=(0.41,))
    one = EyeGenerator(25, seed=5).generate(entry)
    gen = EyeGenerator(25, seed=5)
    parts = [gen.generate(entry, 300), gen.extend(250), gen.extend(350)]
    for name in ("yaw", "pitch", "upper_lid", "lower_lid", "head", "blink"):
        joined = np.concatenate([getattr(p, name) for p in parts])
        assert np.allclose(joined, getattr(one, name), atol=1e-9), name
    assert gen.frame == 900 and gen.state.behaviour == "default"


def test_open_ended_default_keeps_moving_and_streamed_pursuits_stay_continuous():
    gen = EyeGenerator(25, seed=2, talking=True)
    gen.generate(EyeEntry("default", 50, mode="talking", params=(0.41,)))
    idle = [gen.extend(250) for _ in range(8)]                # 84 s of idling in chunks
    yaw = np.concatenate([c.yaw for c in idle])
    assert np.ptp(yaw) > 3 * AU_PER_DEG
    last = gen.state
    for direction, mag in (("left", 12), ("upleft", 14), ("up", 13)):
        chunk = gen.generate(EyeEntry("pursuit", 10, direction=direction, magnitude=mag, head=True))
        first = np.array([chunk.yaw[0] + chunk.head[0, 1], chunk.pitch[0] + chunk.head[0, 0]]) / AU_PER_DEG
        assert np.hypot(first[0] - last.gaze_yaw, first[1] - last.gaze_pitch) < 1.0
        last = gen.state


def test_behaviours_are_visibly_distinct():
    fps, seed = 25, 4
    lids, heads = {}, {}
    for raw in (["default", "listening", 0.75, 750], ["concentration", 0.5, 750],
                ["discomfort", 0.5, 0.5, 750], ["distress", 0.5, 750], ["ironic", 0.5, 750]):
        t = render([raw], fps=fps, seed=seed)
        lids[raw[0]] = np.median(t.values[25:, 18])
        heads[raw[0]] = np.abs(t.values[40:, HEAD_PITCH:HEAD_ROLL + 1]).mean(axis=0) / AU_PER_DEG
    assert lids["ironic"] > lids["concentration"] > lids["default"] + 50 > lids["distress"] + 100
    assert heads["default"].max() == 0
    assert heads["concentration"][0] > 2.5 and heads["distress"][0] > 1.5
    assert heads["discomfort"][1] > 2.5 and heads["ironic"][2] > 2.5


def test_ironic_rolls_the_eyes_up_then_sideways_and_back():
    fps = 50
    t = render([["ironic", 1.0, 100]], fps=fps)
    gaze_yaw = (t.values[:, YAW_L] + t.values[:, HEAD_YAW]) / AU_PER_DEG
    gaze_pitch = (t.values[:, PITCH_L] + t.values[:, HEAD_PITCH]) / AU_PER_DEG
    up = np.argmin(gaze_pitch[:40])
    assert gaze_pitch[up] < -22 and abs(gaze_yaw[up]) < 3        # 25 degrees up first
    side = np.abs(gaze_yaw[:80]).argmax()
    assert side > up and abs(gaze_yaw[side]) > 18 and gaze_pitch[side] < -8   # then up-sideways
    assert np.hypot(gaze_yaw[85], gaze_pitch[85]) < 3             # and back


def test_bad_entries_are_errors_naming_the_entry():
    with pytest.raises(FDLScriptError, match="entry 2.*unknown eye behaviour"):
        EyeModule([EyeEntry("lookTo", 5, 1, "left", 10.0), EyeEntry("wink", 5, 2)])
    with pytest.raises(FDLScriptError, match="entry 1.*2 numeric parameters"):
        EyeModule([EyeEntry("discomfort", 5, 1, params=(0.5,))])
    with pytest.raises(FDLScriptError, match="entry 3.*between 0 and 1"):
        EyeModule([EyeEntry("distress", 5, 3, params=(1.5,))])
    with pytest.raises(FDLScriptError, match="entry 1.*mode"):
        EyeModule([EyeEntry("default", 5, 1, mode="shouting", params=(0.5,))])
    with pytest.raises(FDLScriptError, match="entry 4.*direction"):
        EyeModule([EyeEntry("pursuit", 5, 4)])


def test_a_stream_of_short_pursuits_tracks_a_moving_target_smoothly():
    fps = 25
    gen = EyeGenerator(fps, seed=1)
    targets = 15 * np.cos(np.pi * np.arange(100) / 50)         # a face sweeping left-right-left
    parts = [gen.generate(EyeEntry("pursuit", 50, direction="left" if x > 0 else "right",
                                   magnitude=abs(float(x)), head=True), 2) for x in targets]
    gaze = np.concatenate([p.yaw + p.head[:, 1] for p in parts]) / AU_PER_DEG
    want = np.repeat(targets, 2)
    speed = np.diff(gaze) * fps
    assert np.abs(gaze[25:] - want[25:]).max() < 3.0            # follows with a short lag
    assert np.abs(speed).max() < 40.0 and np.abs(np.diff(speed)).max() < 15.0   # no jerks or stalls


def test_planning_and_rendering_agree_on_every_move_profile():
    from fdl_addon.engine.eyes.motion import ARC, SACCADE, SMOOTH, Trajectory

    traj = Trajectory((0.0, 0.0))
    traj.add(0.0, 0.05, (10.0, 0.0), SACCADE)
    traj.add(0.2, 0.5, (0.0, 10.0), ARC)
    traj.add(0.8, 0.6, (-5.0, -5.0), SMOOTH)
    traj.add(1.0, 0.4, (3.0, 1.0), SMOOTH)        # re-targeted mid-move: keeps its velocity
    times = np.linspace(-0.1, 1.6, 500)
    rendered = traj.render(times)
    scalar = np.array([traj.value_at(t) for t in times])
    assert np.allclose(rendered, scalar, atol=1e-9)
    assert np.allclose(np.hypot(*rendered[(times > 0.25) & (times < 0.65)].T), 10.0)   # the arc
    # no kink where the smooth move was re-targeted: the same velocity just before and after
    eps = 1e-4
    before = (traj.value_at(1.0 - eps) - traj.value_at(1.0 - 2 * eps)) / eps
    after = (traj.value_at(1.0 + 2 * eps) - traj.value_at(1.0 + eps)) / eps
    assert np.linalg.norm(before) > 10 and np.allclose(before, after, atol=0.1)
