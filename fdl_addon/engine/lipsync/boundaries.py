"""Moving PocketSphinx's phone boundaries inside speech to where the sound changes.

PocketSphinx decides phones on 10 ms frames, and its acoustic model puts some boundaries
consistently off from where people hear them (a nasal runs into the vowel after it). Five steps
place each boundary between two speech phones more precisely:

1. where the two phones differ in manner of articulation (vowel, stop, fricative, nasal,
   approximant), the boundary moves to the largest spectral change within ``REACH`` of it: the
   distance between the log band energies ``SPAN`` before and after each point, every ``HOP``.
   PocketSphinx has found the right pair of phones; the change between them is sharp (a vowel's
   formants start, frication stops), so the largest change nearby is their edge.
2. what PocketSphinx still gets wrong the same way every time is then taken off: the median signed
   error (aligned - labelled) after step 1, per manner pair, on the hand-labelled phones of TIMIT
   speakers of dialect regions 1-2, kept where the speakers of both regions agree on the
   direction and it is at least 3 ms. At a boundary between two words PocketSphinx errs further,
   the same way for the speakers of both regions (later between vowels, from a vowel into an
   approximant and from a nasal into a vowel; earlier from a stop into a fricative or an
   approximant), so a word boundary also moves by ``WORD_OFFSETS``: the residual median there
   after the other steps, fitted the same way on the pairs that regions 1-2 have at least ten
   times (and regions 3-4 five), and kept where regions 3-4, and regions 1-2 in white noise at
   20 dB SNR, agree on the direction.
3. where one word ends and the next begins with the same continuant phone ("this skirt", "Carl
   lives": one hiss, one l) and both copies together are no longer than one long consonant
   (``SHARED_LONGEST``), it is one sound said once, and PocketSphinx splits it between its copies
   (on TIMIT it gives the first 35-65 % of it). Hand labels give such a sound to the word it ends
   (TIMIT's ``.wrd`` end the first word at the end of the sound, whether the next starts there or
   overlaps it), so the word boundary goes to the end of the sound, the second copy keeping
   ``SHORTEST``. The mouth is the same either way; the word's end (a marker, a nudge) is then where
   people put it. Longer copies are the same sound said twice (two words said apart, as
   espeak-ng's are when joined) and stay. Stops are left out: a doubled stop ("that time") has one
   closure and its own release, which PocketSphinx finds, and so are voicing partners ("enough
   voice"), which TIMIT labels as two sounds.

4. where a nasal meets a vowel, the boundary moves to the steepest rise (nasal -> vowel: the
   release) or fall (vowel -> nasal: the closure) of the level between ``EDGE_LOW_HZ`` and
   ``EDGE_HIGH_HZ``, up to ``EDGE_REACH`` away and no further than either phone's middle. The
   mouth is shut (or the tongue seals it) during a nasal, whose murmur is a low resonance; the
   vowel's formants fill that band the moment the mouth opens, whereas the whole-band change of
   step 1 is blurred by the murmur that goes on through the boundary. Into a word that starts
   with its vowel the boundary only moves earlier: such a vowel often starts with a glottal stop
   or a creak (TIMIT's ``q``), which holds the rise back past the end of the nasal (and the word).
5. where the spectrum glides from one phone to the other -- a vowel and an approximant, two vowels,
   two approximants of one word ("already": l into r; across words, as "purple wave", the cut cost
   more than it gave on words said apart and joined, and 0.003 on TIMIT): formants move, and the
   largest change of step 1 is no sharper there than anywhere in the glide -- the boundary moves to
   the point, up to ``GLIDE_REACH`` away and between the two phones' middles, where the spectral
   envelope (the first ``CEPSTRA`` cepstral coefficients of the band energies: formants, not
   harmonics) is as far from that near the middle of the phone before as from that near the middle
   of the one after (the glide's midway; "near the middle": over the third of the span between the
   middles next to each).

On TIMIT (``bench/lipsync_real.py``) steps 4 and 5 (before: step 5 on the band energies at three
points of each phone, and not between two approximants) bring 0.827 -> 0.836 of the phone
boundaries within 20 ms of the labels (regions 1-2: 0.817 -> 0.829, regions 3-4: 0.836 -> 0.843).
Two copies of one phone are no glide and stay.

Speakers of regions 3-4 were held out to check every step (``bench/lipsync_real.py``). Boundaries
next to a pause are left alone: :mod:`.refine` places those from the sound's level.
"""

from __future__ import annotations

import numpy as np

from .timeline import SIL, Phone

VOWELS = frozenset("AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW".split())
STOPS = frozenset("P B T D K G CH JH".split())
FRICATIVES = frozenset("F V TH DH S Z SH ZH HH".split())
NASALS = frozenset("M N NG".split())
APPROXIMANTS = frozenset("L R W Y".split())
_MANNERS = (("vowel", VOWELS), ("stop", STOPS), ("fricative", FRICATIVES), ("nasal", NASALS),
            ("approximant", APPROXIMANTS))
MANNER = {phone: name for name, phones in _MANNERS for phone in phones}

REACH = 0.012                # a boundary moves at most this far to the spectral change (seconds)
HOP = 0.002                  # points of the spectral change this far apart
SPAN = 0.008                 # the change at a point compares the spectra this far before and after it
WINDOW = 0.016               # spectrum window
BANDS = 20                   # log-spaced bands from LOWEST_HZ to 8 kHz (or the Nyquist frequency)
LOWEST_HZ = 125.0
SHORTEST = 0.02              # no move leaves a phone shorter than this (seconds)
#: Two copies of one phone across a word boundary this long at most are one sound (TIMIT: 9 in 10 of
#: its fricatives, nasals and liquids last under 121 ms; espeak-ng's words said apart and joined
#: give two copies of 150 ms and more).
SHARED_LONGEST = 0.15
BATCH = 512                  # boundaries whose spectra are computed at a time (bounded memory)
#: Manner pairs whose spectrum glides from one phone to the other (formants moving): their
#: boundary is the midway point of the glide, found up to GLIDE_REACH from where steps 1-3 put it.
GRADUAL = frozenset({("approximant", "vowel"), ("vowel", "approximant"), ("vowel", "vowel"),
                     ("approximant", "approximant")})
GLIDE_REACH = 0.03
CEPSTRA = 13                 # cepstral coefficients of a glide's spectral envelope
GLIDE_POINTS = 6             # spectra averaged for each phone's reference near its middle
#: Manner pairs whose boundary is where the mouth opens or closes: +1 the level of
#: EDGE_LOW_HZ-EDGE_HIGH_HZ rises there, -1 it falls.
EDGES = {("nasal", "vowel"): 1, ("vowel", "nasal"): -1}
EDGE_LOW_HZ, EDGE_HIGH_HZ = 500.0, 3000.0
EDGE_REACH = 0.03
EDGE_SPAN = 0.006            # the rise at a point compares the band's level this far before and after it

#: (manner before, manner after) -> how late PocketSphinx still puts their boundary (seconds).
OFFSETS = {("nasal", "vowel"): 0.005, ("stop", "approximant"): -0.0045, ("vowel", "approximant"): -0.003,
           ("fricative", "stop"): 0.003}
#: ... and how much later still where the two phones belong to different words (seconds).
WORD_OFFSETS = {("nasal", "vowel"): 0.004, ("stop", "approximant"): -0.0041, ("stop", "fricative"): -0.0066,
                ("vowel", "approximant"): 0.0111, ("vowel", "vowel"): 0.0101}


def _band_edges(rate: int, win: int) -> np.ndarray:
    top = min(8000.0, rate / 2)
    bins = np.clip(np.round(np.geomspace(LOWEST_HZ, top, BANDS + 1) * win / rate).astype(int), 1, win // 2)
    return bins[np.concatenate([[True], np.diff(bins) > 0])]        # (np.unique: 20 ms to import on first use)


def _changes(samples: np.ndarray, rate: int, times: np.ndarray) -> np.ndarray:
    """For each time, the spectral change at the 2 * REACH / HOP + 1 points around it
    (rows: times; columns: from REACH before to REACH after)."""
    hop, win, span = round(HOP * rate), round(WINDOW * rate), round(SPAN / HOP)
    reach = round(REACH / HOP)
    pad = win + (reach + span) * hop
    length = 2 * (reach + span) * hop + win           # the samples under one time's windows
    edges = _band_edges(rate, win)
    taper = np.hanning(win)
    padded = np.concatenate([np.zeros(pad), samples, np.zeros(pad)]).astype(np.float64)
    out = np.empty((len(times), 2 * reach + 1))
    for k in range(0, len(times), BATCH):
        starts = np.round(times[k:k + BATCH] * rate).astype(int) + win - win // 2
        pieces = padded[starts[:, None] + np.arange(length)]
        # (a strided view of each time's samples: 6 times less to gather than one row per window)
        frames = np.lib.stride_tricks.sliding_window_view(pieces, win, axis=1)[:, ::hop] * taper
        power = np.abs(np.fft.rfft(frames, axis=2)[:, :, :edges[-1] + 1]) ** 2
        level = 10.0 * np.log10(np.add.reduceat(power, edges[:-1], axis=2) + 1e-10)
        out[k:k + BATCH] = np.linalg.norm(level[:, 2 * span:] - level[:, :-2 * span], axis=2)
    return out


def _moved(phones: list[Phone], i: int, t: float) -> None:
    """The boundary after phone ``i`` put at ``t`` (to 0.1 ms)."""
    a, b = phones[i], phones[i + 1]
    t = round(t, 4)
    phones[i] = Phone(a.start, t, a.phoneme, a.word, a.word_index)
    phones[i + 1] = Phone(t, b.end, b.phoneme, b.word, b.word_index)


def _snapped(phones: list[Phone], samples: np.ndarray, rate: int) -> list[Phone]:
    """Step 1: boundaries between phones of different manners on the largest spectral change."""
    out = list(phones)
    at = [i for i in range(len(out) - 1) if SIL not in (out[i].phoneme, out[i + 1].phoneme)
          and MANNER.get(out[i].phoneme) != MANNER.get(out[i + 1].phoneme)]
    if not at or len(samples) == 0:
        return out
    change = _changes(samples, rate, np.array([out[i].end for i in at]))
    reach = round(REACH / HOP)
    steps = np.arange(-reach, reach + 1) * HOP
    for row, i in enumerate(at):
        a, b = out[i], out[i + 1]
        candidates = a.end + steps
        allowed = (candidates >= a.start + SHORTEST) & (candidates <= b.end - SHORTEST)
        if not allowed.any() or np.ptp(change[row][allowed]) < 1e-6:      # nothing changes there
            continue
        _moved(out, i, float(candidates[np.flatnonzero(allowed)[np.argmax(change[row][allowed])]]))
    return out


def _shifted(phones: list[Phone]) -> list[Phone]:
    """Step 2: each boundary between two speech phones moved by its manner pair's offset, and a
    word boundary by its word offset too (as far as both phones keep SHORTEST)."""
    out = list(phones)
    for i in range(len(out) - 1):
        a, b = out[i], out[i + 1]
        if a.phoneme == SIL or b.phoneme == SIL:
            continue
        pair = (MANNER.get(a.phoneme), MANNER.get(b.phoneme))
        offset = OFFSETS.get(pair, 0.0) + (WORD_OFFSETS.get(pair, 0.0) if a.word_index != b.word_index else 0.0)
        if not offset:
            continue
        target = a.end - offset
        t = min(max(target, a.start + SHORTEST), b.end - SHORTEST)
        if not min(a.end, target) <= t <= max(a.end, target):    # a phone already that short
            continue
        _moved(out, i, t)
    return out


def _one_sound(a: Phone, b: Phone) -> bool:
    """Whether the end of one word and the start of the next are a single sound."""
    return (a.phoneme == b.phoneme and MANNER.get(a.phoneme) in ("fricative", "nasal", "approximant")
            and b.end - a.start <= SHARED_LONGEST + 1e-9)


def _shared_to_the_first(phones: list[Phone]) -> list[Phone]:
    """Step 3: a sound two words share belongs to the first one, up to SHORTEST before its end."""
    out = list(phones)
    for i in range(len(out) - 1):
        a, b = out[i], out[i + 1]
        if a.word_index == b.word_index or SIL in (a.phoneme, b.phoneme) or not _one_sound(a, b):
            continue
        _moved(out, i, max(b.end - SHORTEST, a.end))
    return out


def _power(samples: np.ndarray, rate: int, times: np.ndarray) -> np.ndarray:
    """Power spectra (rows: times) of a Hann WINDOW centred on each time."""
    win = round(WINDOW * rate)
    padded = np.concatenate([np.zeros(win), samples, np.zeros(win)]).astype(np.float64)
    starts = np.clip(np.round(times * rate).astype(int) + win - win // 2, 0, len(padded) - win)
    return np.abs(np.fft.rfft(padded[starts[:, None] + np.arange(win)] * np.hanning(win), axis=1)) ** 2


def _band_levels(samples: np.ndarray, rate: int, times: np.ndarray) -> np.ndarray:
    """Log band energies (rows: times) of a WINDOW centred on each time."""
    edges = _band_edges(rate, round(WINDOW * rate))
    power = _power(samples, rate, times)[:, :edges[-1] + 1]
    return 10.0 * np.log10(np.add.reduceat(power, edges[:-1], axis=1) + 1e-10)


def _cepstra(levels: np.ndarray) -> np.ndarray:
    """The first CEPSTRA coefficients of the cosine transform of log band energies (last axis):
    the spectral envelope, smoothed over the bands."""
    n = levels.shape[-1]
    basis = np.cos(np.pi * np.outer(np.arange(min(CEPSTRA, n)), np.arange(n) + 0.5) / n)
    return levels @ basis.T


def _between_middles(phones: list[Phone], i: int, reach: float) -> tuple[float, float]:
    """Where the boundary after phone ``i`` may go: up to ``reach`` from it, no further than either
    phone's middle, and leaving both SHORTEST."""
    a, b = phones[i], phones[i + 1]
    return (max(a.end - reach, (a.start + a.end) / 2, a.start + SHORTEST),
            min(a.end + reach, (b.start + b.end) / 2, b.end - SHORTEST))


def _opened(phones: list[Phone], samples: np.ndarray, rate: int) -> list[Phone]:
    """Step 4: a boundary where the mouth opens or closes (EDGES) on the steepest rise or fall of the
    level of EDGE_LOW_HZ-EDGE_HIGH_HZ within EDGE_REACH, between the two phones' middles."""
    out = list(phones)
    at = [i for i in range(len(out) - 1) if (MANNER.get(out[i].phoneme), MANNER.get(out[i + 1].phoneme)) in EDGES]
    if not at or len(samples) == 0:
        return out
    span = round(EDGE_SPAN / HOP)
    steps = np.arange(-round(EDGE_REACH / HOP) - span, round(EDGE_REACH / HOP) + span + 1) * HOP
    win = round(WINDOW * rate)
    freqs = np.fft.rfftfreq(win, 1 / rate)
    band = (freqs >= EDGE_LOW_HZ) & (freqs < EDGE_HIGH_HZ)
    for k in range(0, len(at), BATCH // 16):
        rows = at[k:k + BATCH // 16]
        times = np.array([out[i].end for i in rows])[:, None] + steps
        level = 10.0 * np.log10(_power(samples, rate, times.ravel())[:, band].sum(axis=1) + 1e-10)
        level = level.reshape(len(rows), -1)
        for i, row, t in zip(rows, level, times, strict=True):
            sign = EDGES[(MANNER[out[i].phoneme], MANNER[out[i + 1].phoneme])]
            rise = sign * (row[2 * span:] - row[:-2 * span])
            candidates = t[span:-span]
            lo, hi = _between_middles(out, i, EDGE_REACH)
            allowed = (candidates >= lo - 1e-9) & (candidates <= hi + 1e-9)
            if sign > 0 and out[i].word_index != out[i + 1].word_index:
                allowed &= candidates <= out[i].end + 1e-9        # (a glottal onset delays the rise)
            if not allowed.any() or np.ptp(rise[allowed]) < 1e-6:          # nothing changes there
                continue
            _moved(out, i, float(candidates[allowed][np.argmax(rise[allowed])]))
    return out


def _gradual(a: Phone, b: Phone) -> bool:
    """Whether the boundary between ``a`` and ``b`` is a glide (step 5): a GRADUAL manner pair of
    two different phones, two approximants only inside a word."""
    pair = (MANNER.get(a.phoneme), MANNER.get(b.phoneme))
    return (pair in GRADUAL and a.phoneme != b.phoneme
            and not (pair == ("approximant", "approximant") and a.word_index != b.word_index))


def _midway(phones: list[Phone], samples: np.ndarray, rate: int) -> list[Phone]:
    """Step 5: a gradual boundary (GRADUAL pairs) on the point nearest it, within GLIDE_REACH and
    between the two phones' middles, where the spectral envelope is as far from that near the
    middle of the phone before as from that near the middle of the one after."""
    out = list(phones)
    at = [i for i in range(len(out) - 1) if _gradual(out[i], out[i + 1])]
    if not at or len(samples) == 0:
        return out
    steps = np.arange(-round(GLIDE_REACH / HOP), round(GLIDE_REACH / HOP) + 1) * HOP
    near = np.arange(GLIDE_POINTS) / GLIDE_POINTS / 3           # the third of the span next to a middle
    for k in range(0, len(at), BATCH // 16):
        rows = at[k:k + BATCH // 16]
        middles = np.array([[(out[i].start + out[i].end) / 2, (out[i + 1].start + out[i + 1].end) / 2] for i in rows])
        span = middles[:, 1:] - middles[:, :1]
        times = np.concatenate([middles[:, :1] + span * near, middles[:, 1:] - span * near,
                                np.array([out[i].end for i in rows])[:, None] + steps], axis=1)
        spectra = _cepstra(_band_levels(samples, rate, times.ravel())).reshape(len(rows), times.shape[1], -1)
        for i, row, t in zip(rows, spectra, times, strict=True):
            candidates = t[2 * GLIDE_POINTS:]
            lo, hi = _between_middles(out, i, GLIDE_REACH)
            allowed = (candidates >= lo - 1e-9) & (candidates <= hi + 1e-9)
            here, candidates = row[2 * GLIDE_POINTS:][allowed], candidates[allowed]
            nearer_after = (np.linalg.norm(here - row[:GLIDE_POINTS].mean(axis=0), axis=1)
                            - np.linalg.norm(here - row[GLIDE_POINTS:2 * GLIDE_POINTS].mean(axis=0), axis=1))
            crossings = np.flatnonzero((nearer_after[:-1] < 0) & (nearer_after[1:] >= 0))
            if len(crossings):
                c = candidates[crossings]
                _moved(out, i, float(c[np.argmin(np.abs(c - out[i].end))] + HOP / 2))
    return out


def place_boundaries(phones: list[Phone], samples: np.ndarray, rate: int) -> list[Phone]:
    """The timeline with its boundaries inside speech moved (see the module doc); pauses and
    their edges stay where they are."""
    return _midway(_opened(_shared_to_the_first(_shifted(_snapped(phones, samples, rate))), samples, rate),
                   samples, rate)
