"""The Interactive Module's streaming engine: runtime actions continue from the current state."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from fdl_addon.engine.errors import FDLScriptError
from fdl_addon.engine.expressions import ExpressionDatabase
from fdl_addon.engine.faps import AU_RADIANS
from fdl_addon.engine.interactive.snippets import parse_snippet
from fdl_addon.engine.interactive.streaming import StreamingEngine
from fdl_addon.engine.storyboard import ExpressionEntry, EyeEntry
from fdl_addon.engine.sync import CLOSED_LIDS

DEG = np.pi / 180.0 / AU_RADIANS          # AU per degree
YAW, PITCH, LID, HEAD_YAW, CORNER = 22, 24, 18, 48, 11     # columns of FAPs 23, 25, 19, 49, 12


def _pursuit(direction, magnitude, head=False, frames=50):
    return EyeEntry("pursuit", frames, direction=direction, magnitude=magnitude, head=head)


def _scripted(chunk: int):
    engine = StreamingEngine(25, seed=3, record=True)
    engine.submit(_pursuit("left", 12), at=0.4)
    engine.submit(ExpressionEntry("joy", 50), at=1.6)
    engine.submit(_pursuit("up", 10, head=True), at=2.4)
    engine.submit('expressions = {{"sadness", 30}, {"anger", 30}}', at=2.8)
    while engine.frame < 200:
        engine.render(min(chunk, 200 - engine.frame))
    return engine.recording()


def test_frames_do_not_depend_on_how_the_stream_is_chunked():
    one_by_one, at_once, sevens = _scripted(1), _scripted(200), _scripted(7)
    assert one_by_one.n_frames == 200
    assert one_by_one.rounded().equals(at_once.rounded())
    assert one_by_one.rounded().equals(sevens.rounded())


def test_a_new_pursuit_continues_from_where_the_eyes_are():
    engine = StreamingEngine(25, seed=1, record=True)
    engine.submit(_pursuit("left", 12))
    engine.render(10)                      # mid-way: a 12 degree pursuit takes 0.7 s
    mid = engine.eye_state
    assert 1.0 < mid.gaze_yaw < 11.0
    engine.submit(_pursuit("down", 10))
    engine.render(50)
    values = engine.recording().values
    step = np.abs(np.diff(values[5:, [YAW, PITCH]], axis=0)).max()
    assert step < 2.0 * DEG                # smooth: never a saccade-sized jump
    assert values[10:14, YAW].min() > (mid.eye_yaw - 1.0) * DEG     # no return to the centre first
    end = engine.eye_state
    assert abs(end.gaze_yaw) < 1.0 and end.gaze_pitch == pytest.approx(10.0, abs=1.0)   # + down
    engine.render(50)                      # the pursuit holds after its frames
    assert engine.eye_state.gaze_pitch == pytest.approx(10.0, abs=1.0)


def test_an_expression_blends_in_from_the_current_face():
    database = ExpressionDatabase.load()
    joy, sadness = database.vector("joy"), database.vector("sadness")
    engine = StreamingEngine(25, seed=2, record=True, database=database)
    engine.render(5)
    engine.submit(ExpressionEntry("joy", 40))
    engine.render(25)
    engine.submit(ExpressionEntry("sadness", 30, 0.5))       # interrupts joy while it holds
    engine.render(60)
    corner = engine.recording().values[:, CORNER]
    assert corner[4] == 0 and abs(corner[5]) < 0.2 * abs(joy[CORNER])      # eases in
    assert corner[25] == pytest.approx(joy[CORNER], abs=1)
    assert corner[31] == pytest.approx(joy[CORNER], rel=0.15)              # starts from joy ...
    assert corner[45] == pytest.approx(0.5 * sadness[CORNER], abs=1)       # ... reaches sadness
    assert corner[-1] == pytest.approx(0.0, abs=0.5)                       # then relaxes
    assert np.abs(np.diff(corner)).max() < 0.25 * abs(joy[CORNER] - 0.5 * sadness[CORNER])


def test_blinks_and_idle_head_motion_carry_on_between_events():
    engine = StreamingEngine(25, seed=5, record=True)
    for k in range(10):
        engine.submit(_pursuit("left" if k % 2 else "right", 8))
        engine.render(30)
    values = engine.recording().values
    shut = CLOSED_LIDS[19]
    assert values[:, LID].max() > 0.9 * shut                     # blinks close the lids
    head = values[:, HEAD_YAW]
    assert np.ptp(head) > 0.2 * DEG                              # idle head sway ...
    assert np.abs(np.diff(head)).max() < 0.2 * DEG               # ... smooth across ticks


def test_head_follows_a_pursuit_with_head_yes():
    engine = StreamingEngine(25, seed=4, idle_head=False)
    engine.submit(_pursuit("upleft", 12, head=True))
    frame = None
    for _ in range(40):
        frame = engine.tick()
    assert frame.index == 39 and frame.time == pytest.approx(39 / 25)
    head_pitch, head_yaw, _ = frame.head
    assert head_yaw > 2 * DEG and head_pitch < -2 * DEG          # toward the face's left and up
    assert frame.mask[48] and frame.mask[22]


def test_snippets_run_in_the_sandbox_and_bad_ones_fail_on_submit():
    entries = parse_snippet('eyes = {{"pursuit", "right", 17.0, "yes", 50}}\nexpressions = {{"joy", 20}}')
    assert [type(e).__name__ for e in entries] == ["ExpressionEntry", "EyeEntry"]
    assert entries[1].direction == "right" and entries[1].head is True
    engine = StreamingEngine(25)
    for bad in ('eyes = {{"pursuit", "sideways", 17.0, "yes", 50}}', "eyes = {{", 'os.execute("ls")',
                'expressions = {{"glee", 20}}', 'FDL = {output = "x"}', "x = 1"):
        with pytest.raises(FDLScriptError):
            engine.submit(bad)
    with pytest.raises(FDLScriptError, match="unknown expression"):
        engine.submit(ExpressionEntry("glee", 10))
    with pytest.raises(FDLScriptError):
        engine.submit(EyeEntry("pursuit", 10))                     # no direction
    engine.submit('eyes = {{"lookTo", "down", 10, "no", 10}, {"pursuit", "left", 10, "no", 25}}')
    engine.render(12)
    assert engine.eye_state.gaze_pitch == pytest.approx(10.0, abs=1.5)      # lookTo first ...
    engine.render(40)
    assert engine.eye_state.gaze_yaw == pytest.approx(10.0, abs=1.0)        # ... then the pursuit


def test_one_producer_thread_and_one_consumer():
    engine = StreamingEngine(25, seed=6, record=True)
    directions = ["left", "up", "right", "down"]

    def producer():
        for k in range(200):
            engine.submit(_pursuit(directions[k % 4], 5 + k % 10, frames=10))

    thread = threading.Thread(target=producer)
    thread.start()
    seen = 0
    while thread.is_alive() or seen < 100:
        frame = engine.tick()
        seen += 1
        assert frame.index == seen - 1 and np.all(np.isfinite(frame.values))
    thread.join()
    assert engine.recording().n_frames == seen
