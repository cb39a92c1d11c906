"""The sound features of live speech, block by block, and a hand-made rule's mouth class per hop.

Every 10 ms hop (:data:`HOP`) a 32 ms Hann window (the first window stands for the hops before its
centre) is transformed (numpy FFT) and reduced to a level, five band shares, the spectral centroid
and the first formant's frequency. The level is judged against two trackers that adapt as the
stream goes, so no microphone gain needs setting: the noise floor (a low percentile of the last
5 s) and the speech level (fast up, slow down). Each hop then gets one mouth class:

- ``CLOSED``: silence (level near the floor), a stop closure (a drop of 20 dB under the loudest of
  the last 80 ms) or a voice bar (a voiced closure: all energy under 350 Hz);
- ``ROUNDED``: a hush (sh, ch: energy in 1-4 kHz, little above) or a low voiced sound whose first
  formant is above a nasal murmur's (u, w);
- ``NARROW``: fricatives (energy above 4 kHz) and the other voiced sounds (i, n, l, r, schwa);
- ``OPEN``: a first formant of 560 Hz or more near the speech level (a, e, o).

Speech starts only after :data:`ONSET_HOPS` hops well over the floor (:data:`ONSET_DB`: a breath in
a pause does not open the mouth). A sound after a pause that is mostly above 4 kHz and falls back
:data:`TRANSIENT_DB` under its peak within :data:`TRANSIENT_HOPS` of its start was a transient (a lip
smack, a click of the tongue, a knock on the desk), not the start of speech: a stop's burst is
followed by its aspiration or its vowel, and a short voiced syllable is voiced. The onset is then
taken back (:attr:`MouthClassifier.retracted`), the speech level with it. The live mouth
(:mod:`.phone_mouth`) reads these features, the rule's class and this onset gate beside the phones
PocketSphinx recognises.
"""

from __future__ import annotations

from collections import deque

import numpy as np

RATE = 16000
HOP = 0.01                       # seconds between decisions
WINDOW = 512                     # samples (32 ms at 16 kHz)
ONSET_HOPS = 3                   # loud hops before speech counts as started
SPEECH_TAIL_HOPS = 15            # hops after speech in which a quiet sound may still be part of it
TRANSIENT_HOPS = 6               # an onset whose sound falls back within this many hops was a transient

CLOSED, NARROW, OPEN, ROUNDED = range(4)
#: MPEG-4 viseme -> the class it falls in (how the offline aligner's mouth is compared with ours).
CLASS_OF_VISEME = (CLOSED, CLOSED, NARROW, NARROW, NARROW, NARROW, ROUNDED, NARROW, NARROW, ROUNDED,
                   OPEN, OPEN, NARROW, OPEN, ROUNDED)

_BANDS_HZ = ((80, 350), (350, 1000), (1000, 2200), (2200, 4000), (4000, 8000))
_FREQS = np.fft.rfftfreq(WINDOW, 1.0 / RATE)
_BAND_MASKS = np.array([(_FREQS >= lo) & (_FREQS < hi) for lo, hi in _BANDS_HZ], dtype=np.float64)
_HANN = np.hanning(WINDOW).astype(np.float64)
_VOICED = (_FREQS >= 80) & (_FREQS < 4000)
_F1_LO, _F1_HI = int(np.searchsorted(_FREQS, 200.0)), int(np.searchsorted(_FREQS, 1000.0))
_SMOOTH = np.ones(5) / 5.0
_TINY = 1e-12

# Thresholds, chosen on the development speakers (regions 1-2) of the real-speech set. Levels in dB:
SILENT_DB = 18.0                 # silence: within this of the noise floor
ONSET_DB = 30.0                  # speech starts with ONSET_HOPS hops this far over the floor (not a breath)
CLOSURE_DB = 20.0                # a closure: this far under the loudest of the last RECENT_HOPS hops
VOICE_BAR_DB = 24.0              # ... or a voiced closure (all energy under 350 Hz) this far under it
RECENT_HOPS = 8
OPEN_DB = 14.0                   # open vowels are within this of the speech level
TAIL_DB = 25.0                   # speech is within this of the speech level (a breath in a pause is not)
TRANSIENT_DB = 20.0              # ... falls back this far under its peak
TRANSIENT_HIGH = 0.5             # ... and had this share of its energy above 4 kHz (a click; speech is voiced)
# Shares of the 80 Hz - 8 kHz energy per band (low, F1, F2, F3, high):
FRICATIVE_SHARE = 0.15           # above 4 kHz: a fricative or a stop's burst
VOICE_BAR = 0.75                 # under 350 Hz, with under NO_FORMANTS in 1-4 kHz: a voice bar
NO_FORMANTS = 0.04
HUSH_F2 = 0.80                   # sh/ch/zh: most energy in 1-4 kHz, little above 4 kHz
# Frequencies (Hz): a first formant this high opens the mouth (a, e, o); a centroid this low, with a
# first formant above a nasal murmur's, rounds the lips (u, w).
OPEN_F1_HZ = 560.0
ROUND_CENTROID_HZ = 440.0
NASAL_F1_HZ = 360.0
# The noise floor is the FLOOR_PERCENTILE-th percentile of the levels of the last FLOOR_HOPS hops
# (5 s); the speech level follows every peak and falls by LEVEL_FALL dB per hop. Digital silence
# counts as FLOOR_DB.
FLOOR_PERCENTILE, FLOOR_HOPS, LEVEL_FALL, FLOOR_DB = 2.0, 500, 0.06, -100.0


def _percentile(values: np.ndarray, q: float) -> float:
    """``np.percentile(values, q)`` (linear), by partitioning alone: it runs every hop."""
    at = (len(values) - 1) * q / 100.0
    lo = int(at)
    hi = min(lo + 1, len(values) - 1)
    low, high = np.partition(values, (lo, hi))[[lo, hi]]
    return float(low + (high - low) * (at - lo))


class SoundFeatures:
    """Per-hop features of a stream of samples (16 kHz mono float): feed blocks of any length to
    :meth:`push`, get one ``(level_db, band_shares, centroid_hz, f1_hz)`` per hop completed: the
    level, the shares of the five bands, the spectral centroid of 80 Hz - 4 kHz and the strongest
    frequency of 200 Hz - 1 kHz (the first formant, on a 5-bin smoothed spectrum)."""

    def __init__(self):
        self._buffer = np.zeros(WINDOW)
        self._fill = 0
        self._hop = int(round(HOP * RATE))
        self._pending = 0

    def push(self, block: np.ndarray) -> list[tuple[float, np.ndarray]]:
        out = []
        block = np.asarray(block, dtype=np.float64).ravel()
        while len(block):
            room = WINDOW - self._fill if self._fill < WINDOW else self._hop - self._pending
            take = block[:room]
            block = block[room:]
            if self._fill < WINDOW:
                self._buffer[self._fill:self._fill + len(take)] = take
                self._fill += len(take)
                if self._fill == WINDOW:          # the first window also stands for the hops before its centre
                    first = self._features()
                    out += [first] * (WINDOW // 2 // self._hop + 1)
                continue
            self._buffer[:-len(take)] = self._buffer[len(take):]
            self._buffer[-len(take):] = take
            self._pending += len(take)
            if self._pending == self._hop:
                self._pending = 0
                out.append(self._features())
        return out

    def _features(self) -> tuple[float, np.ndarray, float, float]:
        power = np.abs(np.fft.rfft(self._buffer * _HANN)) ** 2
        bands = _BAND_MASKS @ power
        total = float(bands.sum())
        voiced = power[_VOICED]
        centroid = float(voiced @ _FREQS[_VOICED]) / (float(voiced.sum()) + _TINY)
        near = power[_F1_LO - 2:_F1_HI + 2]
        f1 = float(_FREQS[_F1_LO + np.argmax(np.convolve(near, _SMOOTH, "valid"))])
        return max(10.0 * np.log10(total + _TINY), FLOOR_DB), bands / (total + _TINY), centroid, f1


class MouthClassifier:
    """Hop features -> the hand-made rule's mouth class of each hop, with the level trackers (see
    the module doc). :attr:`sounding` says whether the last hop may be speech: past the onset gate
    and within :data:`TAIL_DB` of the speech level, or within :data:`SPEECH_TAIL_HOPS` of such a hop
    and more than half of :data:`SILENT_DB` over the noise floor (a closure, a word's weak end; a
    breath before the first word or in a pause is not speech). :attr:`retracted` is the number of
    hops just heard that the last hop showed to be a transient, not speech (mostly 0)."""

    def __init__(self):
        self.floor = None                  # dB
        self.level = None                  # dB
        self.sounding = False
        self._since_speech = SPEECH_TAIL_HOPS + 1    # hops since the last one near the speech level
        self._loud_run = 0
        self._speaking = False
        # Since a loud run began after a pause: (hops after its first, peak dB, sum of high shares, level before)
        self._onset: tuple[int, float, float, float] | None = None
        self.retracted = 0
        self._recent: deque[float] = deque(maxlen=RECENT_HOPS)
        self._history = np.empty(FLOOR_HOPS)    # the last FLOOR_HOPS levels, oldest overwritten
        self._heard = 0

    def _transient(self, level_db: float, high: float, before: float) -> int:
        """The hops to take back if this one shows the sound that began after a pause to be a
        transient (mostly above 4 kHz, and back under its peak by TRANSIENT_DB within
        TRANSIENT_HOPS); its onset is taken back with them."""
        if self._loud_run == 1 and not self._speaking and self._since_speech > SPEECH_TAIL_HOPS:
            self._onset = (0, level_db, high, before)
            return 0
        if self._onset is None:
            return 0
        hops, peak, highs, was = self._onset
        if level_db < peak - TRANSIENT_DB and highs / (hops + 1) > TRANSIENT_HIGH:
            self._onset, self._loud_run, self._speaking, self.level = None, 0, False, was
            self._since_speech = SPEECH_TAIL_HOPS + 1
            return hops + 1
        self._onset = (hops + 1, max(peak, level_db), highs + high, was) if hops + 1 < TRANSIENT_HOPS else None
        return 0

    def raw_class(self, level_db: float, shares: np.ndarray, centroid: float, f1_hz: float) -> int:
        """The class of one hop on its own (updates the trackers)."""
        self._history[self._heard % FLOOR_HOPS] = level_db
        self._heard += 1
        if self.level is None:
            self.level = level_db + 30.0
        self.floor = _percentile(self._history[:min(self._heard, FLOOR_HOPS)], FLOOR_PERCENTILE)
        before = self.level
        self.level = level_db if level_db > self.level else max(self.level - LEVEL_FALL, self.floor + 30.0)
        loud = level_db > self.floor + SILENT_DB and level_db > self.level - 45.0
        strong = level_db > self.floor + ONSET_DB
        self._loud_run = self._loud_run + 1 if (loud and (strong or self._speaking)) else 0
        self.retracted = self._transient(level_db, shares[-1], before)
        if self._loud_run >= ONSET_HOPS:
            self._speaking = True
        elif not loud and self._loud_run == 0 and level_db < self.floor + 0.5 * SILENT_DB:
            self._speaking = False
        self._recent.append(level_db)
        drop = max(self._recent) - level_db
        near_speech = self._speaking and level_db > self.level - TAIL_DB
        self._since_speech = 0 if near_speech else self._since_speech + 1
        self.sounding = near_speech or (self._since_speech <= SPEECH_TAIL_HOPS
                                        and level_db > self.floor + 0.5 * SILENT_DB)
        low, f1, f2, f3, high = shares
        formants = f2 + f3
        if not self._speaking or not loud or drop > CLOSURE_DB:
            return CLOSED
        if low > VOICE_BAR and formants < NO_FORMANTS and drop > VOICE_BAR_DB:
            return CLOSED
        if formants > HUSH_F2 and high < FRICATIVE_SHARE:
            return ROUNDED
        if high > FRICATIVE_SHARE:
            return NARROW
        if f1_hz >= OPEN_F1_HZ and level_db > self.level - OPEN_DB:
            return OPEN
        if centroid < ROUND_CENTROID_HZ and f1_hz >= NASAL_F1_HZ:
            return ROUNDED
        return NARROW
