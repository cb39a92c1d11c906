"""Moving PocketSphinx's phone boundaries inside speech to where people hear them.

PocketSphinx's acoustic model places some boundaries between two speech phones consistently off
from hand labels, by the manner of articulation of the two phones: a nasal or a liquid runs about
10 ms into the vowel after it, a vowel gives way to a fricative or a nasal about 5 ms early. The
offsets below are the median signed errors (aligned - labelled) of the project's own alignments
against the hand-labelled phones of TIMIT speakers of dialect regions 1-2, kept only for the pairs
where both regions' speakers agree on the direction and the median is at least 3 ms; speakers of
regions 3-4 were held out to check them (``bench/lipsync_real.py``). Boundaries next to a pause
are left alone: :mod:`.refine` places those from the sound itself.
"""

from __future__ import annotations

from .timeline import SIL, Phone

VOWELS = frozenset("AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW".split())
STOPS = frozenset("P B T D K G CH JH".split())
FRICATIVES = frozenset("F V TH DH S Z SH ZH HH".split())
NASALS = frozenset("M N NG".split())
APPROXIMANTS = frozenset("L R W Y".split())
_MANNERS = (("vowel", VOWELS), ("stop", STOPS), ("fricative", FRICATIVES), ("nasal", NASALS),
            ("approximant", APPROXIMANTS))
MANNER = {phone: name for name, phones in _MANNERS for phone in phones}

#: (manner before, manner after) -> how late PocketSphinx puts their boundary (seconds).
OFFSETS = {
    ("nasal", "vowel"): 0.013, ("approximant", "vowel"): 0.009, ("vowel", "fricative"): -0.005,
    ("vowel", "nasal"): -0.005, ("vowel", "approximant"): -0.006, ("stop", "approximant"): -0.007,
    ("nasal", "stop"): 0.004, ("stop", "fricative"): 0.006,
}
SHORTEST = 0.02              # no move leaves a phone shorter than this (seconds)


def shift_boundaries(phones: list[Phone]) -> list[Phone]:
    """The timeline with each boundary between two speech phones moved by its manner pair's
    offset (as far as both phones keep SHORTEST); pauses and their edges stay where they are."""
    out = list(phones)
    for i in range(len(out) - 1):
        a, b = out[i], out[i + 1]
        if a.phoneme == SIL or b.phoneme == SIL:
            continue
        offset = OFFSETS.get((MANNER.get(a.phoneme), MANNER.get(b.phoneme)))
        if offset is None:
            continue
        target = a.end - offset
        t = min(max(target, a.start + SHORTEST), b.end - SHORTEST)
        if not min(a.end, target) <= t <= max(a.end, target):    # a phone already that short
            continue
        out[i] = Phone(a.start, round(t, 4), a.phoneme, a.word, a.word_index)
        out[i + 1] = Phone(round(t, 4), b.end, b.phoneme, b.word, b.word_index)
    return out
