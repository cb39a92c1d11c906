"""Live speech: a microphone (or a recording played like one) drives the mouth as it is heard.

A :class:`Listener` takes the blocks of an audio source (:mod:`.audio_stream`) on a queue, and a
worker thread turns them into mouth classes (:mod:`.phone_mouth`) and the classes into mouth FAP
frames at the engine's frame rate (:class:`LiveMouth`), which it hands to the streaming engine
(:meth:`~.streaming.StreamingEngine.submit_mouth`). The engine then synchronises them with the
expressions and eyes by the scene rules (``(E + 3V) / 4`` while speaking, the lips pinned at a
closure). Frame ``k`` is the mouth at ``k / fps`` in the audio: it is ready once the audio up to a
short look-ahead past that time has been heard, so a live consumer shows frames as they become
ready (:attr:`Listener.ready_time`) and a recording stays in step with the sound.

:class:`SpeechSession` is the audio-only form (``python -m fdl_addon.engine live-speech``); with a
camera, :class:`~.session.FollowFaces` takes ``listen=``.
"""

from __future__ import annotations

import os
import queue
import threading
import time

import numpy as np

from ..faps import MOUTH, NUM_FAPS, columns
from ..lipsync.constraints import LIP_FAPS
from ..stream import FapStream
from ..visemes import viseme_table
from .audio_stream import FileAudio, Microphone, open_audio
from .mouth_shapes import CLOSED, HOP, NARROW, OPEN, RATE, ROUNDED
from .phone_mouth import LiveClassifier
from .streaming import StreamingEngine

_MOUTH = columns(MOUTH)
_LIPS = columns(LIP_FAPS)

#: Seconds the lips of a closed mouth stay pinned shut (a stop) before it counts as resting (a pause):
#: then an expression's mouth may come back.
CLOSURE_HOLD = 0.12
#: A closed stretch this long is a pause: the speech weight eases to 0 over SPEECH_RAMP.
SPEECH_PAUSE, SPEECH_RAMP = 0.30, 0.15
#: Share of the way to the target shape a frame moves (the rest carries over): no flutter, and at
#: 25 frames/s the shape is reached within two frames (0.7 left a third of the way for the next).
FOLLOW = 0.85
#: A live consumer shows frames at most this late, even if the audio stalls (seconds).
MAX_LAG = 0.3


class LiveMouth:
    """Mouth classes per hop -> mouth FAP frames at ``fps``, in order (one producer thread)."""

    def __init__(self, fps: float, table: np.ndarray | None = None):
        self.fps = float(fps)
        table = viseme_table() if table is None else table
        self._targets = {OPEN: table[10], ROUNDED: table[14], NARROW: 0.5 * (table[7] + table[12])}
        self._classes: dict[int, int] = {}
        self._loudness: dict[int, float] = {}
        self._value = np.zeros(NUM_FAPS)
        self._weight = 0.0
        self._closed_for = SPEECH_PAUSE + SPEECH_RAMP     # seconds the mouth has been closed: at rest
        self.frames = 0                    # frames made

    def add(self, hop: int, cls: int, loudness: float) -> None:
        """The class of hop ``hop`` and its level under the speech level (dB, <= 0)."""
        self._classes[hop] = cls
        self._loudness[hop] = loudness

    def frames_due(self, decided: int, final: bool = False, duration: float | None = None) -> list[tuple]:
        """``(frame, values, weight, override)`` of every frame whose hops are decided (``decided``
        hops so far; ``final``: all of them are, up to ``duration`` seconds)."""
        out = []
        while True:
            t = self.frames / self.fps
            hop = int(round(t / HOP))
            if final:
                if duration is None or t >= duration:
                    break
            elif hop + 1 >= decided:
                break
            out.append(self._frame(hop))
            self.frames += 1
        for h in [h for h in self._classes if h < hop - 2]:
            del self._classes[h], self._loudness[h]
        return out

    def _frame(self, hop: int) -> tuple:
        # The class most of the frame's hops have (at 25 frames/s four hops share a frame), the
        # frame's own hop on a tie.
        near = [self._classes.get(h, CLOSED) for h in (hop - 2, hop - 1, hop, hop + 1)]
        cls = max(range(4), key=lambda c: (near.count(c), c == near[2]))
        override = None
        if cls == CLOSED:            # lips shut at rest at once; pinned (against an expression) at a stop
            self._closed_for += 1.0 / self.fps
            self._value[:] = 0.0
            if self._closed_for <= CLOSURE_HOLD + 0.5 / self.fps:
                override = np.zeros(NUM_FAPS)
                override[_LIPS] = 1.0
        else:
            self._closed_for = 0.0
            target = self._targets[cls]
            if cls == OPEN:                                           # quieter vowels open less
                target = target * float(np.clip(1.0 + self._loudness.get(hop, 0.0) / 20.0, 0.5, 1.0))
            self._value += FOLLOW * (target - self._value)
        pause = self._closed_for - SPEECH_PAUSE
        goal = 1.0 if pause <= 0 else max(0.0, 1.0 - pause / SPEECH_RAMP)
        self._weight = min(goal, self._weight + 0.5)
        values = np.zeros(NUM_FAPS)
        values[_MOUTH] = self._value[_MOUTH]
        weight = np.zeros(NUM_FAPS)
        weight[_MOUTH] = self._weight
        return self.frames, values, weight, override


class Listener:
    """An audio source driving the mouth of ``engine`` (see the module doc). ``record`` keeps the
    audio heard (:meth:`audio`). Errors of the worker thread are re-raised by :meth:`check`."""

    def __init__(self, source: str | os.PathLike | FileAudio | Microphone | None, engine: StreamingEngine, *,
                 record: bool = False, pace: bool = True):
        self.source = open_audio(source, pace=pace)
        self.engine = engine
        self.mouth = LiveMouth(engine.fps)
        self.record = record
        self._classifier = LiveClassifier()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._blocks: list[np.ndarray] = []
        self._heard = 0                    # samples
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._done = threading.Event()

    @property
    def live(self) -> bool:
        return bool(self.source.live)

    @property
    def started_at(self) -> float | None:
        return self.source.started_at

    def start(self) -> Listener:
        """Start the worker, then the source (FDLInputError when it cannot be opened)."""
        self._thread = threading.Thread(target=self._guard, name="fdl-listener", daemon=True)
        self._thread.start()
        try:
            self.source.start(self._queue.put)
        except BaseException:
            self._queue.put(None)
            self._thread.join(2.0)
            raise
        return self

    def stop(self) -> None:
        self.source.stop()
        if self._thread is not None:
            self._thread.join(2.0)
        self.check()

    def check(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    @property
    def finished(self) -> bool:
        """The source has ended and every frame of it is with the engine."""
        return self._done.is_set()

    @property
    def frames(self) -> int:
        """Mouth frames handed to the engine so far."""
        return self.mouth.frames

    @property
    def ready_time(self) -> float:
        """Stream time (seconds) before which every frame's mouth is with the engine."""
        return self.mouth.frames / self.engine.fps

    @property
    def heard(self) -> float:
        """Seconds of audio taken from the source."""
        return self._heard / RATE

    def audio(self) -> np.ndarray:
        """The audio heard (``record=True``), 16 kHz mono float32."""
        return np.concatenate(self._blocks) if self._blocks else np.zeros(0, np.float32)

    def _guard(self) -> None:
        try:
            self._work()
        except BaseException as exc:   # kept for the consumer's thread
            self._error = exc
        finally:
            self._done.set()

    def _work(self) -> None:
        while True:
            block = self._queue.get()
            if block is None:
                break
            self._heard += len(block)
            if self.record:
                self._blocks.append(block)
            self._add(self._classifier.push(block))
            self._emit(self.mouth.frames_due(self._classifier.decided))
        self._add(self._classifier.flush())
        self._emit(self.mouth.frames_due(self._classifier.decided, final=True, duration=self.heard))

    def _add(self, decided) -> None:
        for hop, cls, loudness in decided:
            self.mouth.add(hop, cls, loudness)

    def _emit(self, frames) -> None:
        for frame, values, weight, override in frames:
            self.engine.submit_mouth(frame, values, weight, override)


class SpeechSession:
    """Audio only: the listener and a streaming engine (idle eyes, talking), driven per tick like
    :class:`~.session.FollowFaces`. A paced source is shown as its frames become ready; an unpaced
    one is rendered as fast as it is heard. Every frame is recorded; ``shown_at[k]`` is the
    ``perf_counter()`` at which the consumer had frame ``k``."""

    def __init__(self, source, fps: float = 25.0, *, seed: int = 0, pace: bool = True):
        self.engine = StreamingEngine(fps, seed, talking=True, record=True)
        self.listener = Listener(source, self.engine, pace=pace)
        self.shown_at: list[float] = []

    def start(self) -> SpeechSession:
        self.listener.start()
        return self

    @property
    def finished(self) -> bool:
        return self.listener.finished and self.engine.frame >= self.listener.frames

    def tick(self):
        """Render the frames whose mouth is ready; the newest frame (None before the first)."""
        self.listener.check()
        before = self.engine.frame
        self.engine.render_until(self.listener.ready_time)
        self.shown_at += [time.perf_counter()] * (self.engine.frame - before)
        return self.engine.last_frame

    def stop(self) -> FapStream:
        self.listener.stop()
        return self.engine.recording("live speech")


def live_speech(source, fps: float = 25.0, *, seed: int = 0, pace: bool = True,
                seconds: float | None = None) -> tuple[FapStream, SpeechSession]:
    """Play ``source`` (a recording, or the microphone with ``None``) through the live path to its
    end (or for ``seconds``); the recorded FAP stream and the session (timings)."""
    session = SpeechSession(source, fps, seed=seed, pace=pace).start()
    try:
        while not session.finished:
            if seconds is not None and session.listener.heard >= seconds:
                session.listener.source.stop()
            session.tick()
            time.sleep(0.004 if pace else 0.0005)
        session.tick()
    finally:
        stream = session.stop()
    return stream, session

