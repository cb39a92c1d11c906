"""Mouth classes of live speech from PocketSphinx's phone recogniser, run as the audio comes in.

Every 10 ms block goes to two listeners at once:

- :class:`PhoneLoop`: PocketSphinx's all-phone search (the bundled US-English acoustic model, its
  phone trigram, context-independent phones), fed block by block; after each block its best path
  so far gives the phones of the audio up to the last phone it has closed;
- the sound features, the onset gate and the hand-made rule of :mod:`.mouth_shapes`.

Hop ``h`` is decided once :data:`LAG_HOPS` more hops have been heard. Its class is the one of the
viseme the offline aligner's mapping (:func:`~..lipsync.phonemes.viseme_segments`, the same table
for both) gives the recognised phone at ``h`` (open where that is narrow but the sound has an open
vowel's first formant: the recogniser often hears an open vowel as a central one); past the last
phone the recogniser has closed, the sound rule's class stands in. Where the sound cannot be speech
(:attr:`~.mouth_shapes.MouthClassifier.sounding`: before the first speech onset, and near the noise
floor) the mouth stays closed whatever was recognised, so a pause, a breath before the first word or
a steady noise never moves it.

Nothing here is trained: the recogniser is PocketSphinx's own model, the mapping the project's
phoneme -> viseme table. The recogniser's utterance is restarted in a pause (and at the latest every
:data:`MAX_UTTERANCE_HOPS`), so reading its best path stays cheap on a long stream; a loaded decoder
(0.25 s to load) is kept for the next stream of the process.
"""

from __future__ import annotations

import os
import threading
from collections import deque

import numpy as np

from ..lipsync.audio import to_pcm16
from ..lipsync.decoder import FILLER
from ..lipsync.phonemes import viseme_segments
from ..lipsync.timeline import SIL, Phone
from .mouth_shapes import CLASS_OF_VISEME, CLOSED, HOP, NARROW, OPEN, RATE, MouthClassifier, SoundFeatures

#: Hops heard after a hop before it is decided (60 ms: with the 10 ms frame pairing of
#: :class:`~.listen.LiveMouth`, a frame is ready 80 ms after its time). On the development speakers
#: 9 hops agreed no better, 3 clearly worse. No fewer than :data:`~.mouth_shapes.TRANSIENT_HOPS`: by
#: then a transient is known as one.
LAG_HOPS = 6
#: All-phone search settings, chosen on the development speakers: language weight 1 (the phone
#: trigram's default 6.5 lets it override the sound; 2 already agrees 0.1 less), beams of 1e-8 (wider
#: ones agree no better and cost more). Triphones (``allphone_ci`` off) agree 0.02 more but cost
#: four times the CPU: over the live path's budget.
LANGUAGE_WEIGHT, BEAM = 1.0, 1e-8
#: The recognised phones kept for deciding (the ones around the decided hop are among the last).
RECENT_PHONES = 24
#: The best path is read again after this many hops (in between, the last reading stands).
READ_EVERY = 2
#: Restart the recogniser after this many quiet hops in a row (a pause), or after this many hops.
PAUSE_HOPS, MAX_UTTERANCE_HOPS = 30, 2000
_HOP = int(round(HOP * RATE))

_idle: list = []                            # loaded decoders no stream is using
_idle_lock = threading.Lock()


def _decoder():
    """A loaded decoder, its cepstral mean back at the model's start value (so what a stream
    decides does not depend on the streams before it), and that start value."""
    with _idle_lock:
        if _idle:
            decoder, start = _idle.pop()
            decoder.set_cmn(start)
            return decoder, start
    from pocketsphinx import Decoder, get_model_path  # imported late: the rest of the engine must not need it

    model = get_model_path()
    decoder = Decoder(hmm=os.path.join(model, "en-us", "en-us"),
                      allphone=os.path.join(model, "en-us", "en-us-phone.lm.bin"),
                      lw=LANGUAGE_WEIGHT, beam=BEAM, pbeam=BEAM, loglevel="FATAL")
    return decoder, decoder.get_cmn(False)


class PhoneLoop:
    """PocketSphinx's all-phone search over a stream: :meth:`push` samples, read
    :meth:`timeline` (seconds since the stream's start), :meth:`restart` in a pause, :meth:`close`
    at the end (the decoder goes back for the next stream)."""

    def __init__(self):
        self._decoder, self._cmn_start = _decoder()
        self._decoder.start_utt()
        self.start = 0                      # hop where the current utterance starts
        self.hops = 0                       # hops pushed in it
        self._before: list[Phone] = []      # the last closed utterance's last phones

    def push(self, samples: np.ndarray) -> None:
        self._decoder.process_raw(to_pcm16(samples), False, False)
        self.hops += len(samples) // _HOP

    def _current(self) -> list[Phone]:
        return [Phone((self.start + s.start_frame) * HOP, (self.start + s.end_frame + 1) * HOP,
                      SIL if FILLER.match(s.word) else s.word) for s in self._decoder.seg() or ()]

    def timeline(self) -> list[Phone]:
        """The phones placed so far (the last utterance's tail, then the current one's), in order."""
        return self._before + self._current()

    def restart(self) -> None:
        self._decoder.end_utt()
        self._before = self._current()[-RECENT_PHONES:]
        self.start += self.hops
        self.hops = 0
        self._decoder.start_utt()

    def close(self) -> None:
        self._decoder.end_utt()
        with _idle_lock:
            _idle.append((self._decoder, self._cmn_start))


class LiveClassifier:
    """Blocks of samples in, ``(hop, class, loudness)`` out, :data:`LAG_HOPS` hops behind (see the
    module doc). ``loudness``: the hop's level under the speech level, dB (<= 0)."""

    def __init__(self):
        self._features = SoundFeatures()
        self._sound = MouthClassifier()
        self._loop = PhoneLoop()
        self._pending = np.zeros(0, np.float32)    # samples short of a hop
        self._rows: deque[tuple[int, bool, float]] = deque()    # (rule's class, sounding, loudness)
        self._first = 0                     # hop of self._rows[0]
        self._quiet_run = 0
        self._segments: list = []           # visemes of the recognised phones, as last read
        self._read_at: int | None = None    # hops heard at that reading (None: read again)
        self.heard = 0                      # hops of audio heard
        self.decided = 0                    # hops decided

    def push(self, block: np.ndarray) -> list[tuple[int, int, float]]:
        """The hops decided by ``block`` (any length): it is taken hop by hop, so what is decided
        does not depend on how the audio was cut into blocks."""
        samples = np.concatenate([self._pending, np.asarray(block, dtype=np.float32).ravel()])
        whole = len(samples) // _HOP * _HOP
        self._pending = samples[whole:]
        out = []
        for at in range(0, whole, _HOP):
            out += self._hop(samples[at:at + _HOP])
        return out

    def _hop(self, samples: np.ndarray) -> list[tuple[int, int, float]]:
        for hop in self._features.push(samples):
            raw = self._sound.raw_class(*hop)
            for back in range(1, min(self._sound.retracted, len(self._rows)) + 1):    # a transient after all
                self._rows[-back] = (self._rows[-back][0], False, self._rows[-back][2])
            self._rows.append((raw, self._sound.sounding, min(0.0, hop[0] - self._sound.level)))
            self._quiet_run = 0 if self._sound.sounding else self._quiet_run + 1
        self._loop.push(samples)
        self.heard += 1
        out = []
        while self.decided + LAG_HOPS < self.heard and self.decided < self._first + len(self._rows):
            out.append(self._decide(self.decided))
        if (self._quiet_run >= PAUSE_HOPS and self._loop.hops > PAUSE_HOPS) or self._loop.hops >= MAX_UTTERANCE_HOPS:
            self._loop.restart()
            self._read_at = None
        return out

    def flush(self) -> list[tuple[int, int, float]]:
        """Decide the hops left at the end of the stream (and hand the recogniser back)."""
        self._read_at = None
        out = [self._decide(h) for h in range(self.decided, max(self.heard, self._first + len(self._rows)))]
        self._loop.close()
        return out

    def _decide(self, hop: int) -> tuple[int, int, float]:
        raw, sounding, loudness = self._rows[min(max(hop - self._first, 0), len(self._rows) - 1)]
        cls = self._recognised(hop, raw) if sounding else CLOSED
        self.decided = hop + 1
        while len(self._rows) > 1 and self._first < hop:
            self._rows.popleft()
            self._first += 1
        return hop, cls, loudness

    def _recognised(self, hop: int, raw: int) -> int:
        """The class of the recognised phone at ``hop``, or ``raw`` past the last one closed."""
        if self._read_at is None or self.heard - self._read_at >= READ_EVERY:
            self._segments = viseme_segments(self._loop.timeline()[-RECENT_PHONES:])
            self._read_at = self.heard
        t = (hop + 0.5) * HOP
        for s in reversed(self._segments):
            if s.start <= t < s.end:
                cls = CLASS_OF_VISEME[s.viseme]
                return OPEN if cls == NARROW and raw == OPEN else cls
            if s.end <= t:
                break
        return raw


def classify(samples: np.ndarray) -> np.ndarray:
    """The class of every hop of a whole recording (16 kHz mono), as the stream would decide it."""
    classifier = LiveClassifier()
    out = classifier.push(samples) + classifier.flush()
    return np.array([c for _, c, _ in out], dtype=np.int64)
