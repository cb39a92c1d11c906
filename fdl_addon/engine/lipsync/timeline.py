"""The result of an alignment: phonemes in time, each tied to its transcript word; word nudges."""

from __future__ import annotations

from dataclasses import dataclass

SIL = "SIL"


@dataclass(frozen=True)
class Phone:
    """One aligned phoneme: seconds, ARPAbet without stress (``SIL`` for silence), its word."""

    start: float
    end: float
    phoneme: str
    word: str = ""
    word_index: int = -1


@dataclass(frozen=True)
class Alignment:
    """The phoneme timeline of a whole recording, contiguous from 0 to ``duration``."""

    phones: tuple[Phone, ...]
    duration: float
    warnings: tuple[str, ...] = ()

    def words(self) -> list[tuple[int, str, float, float]]:
        """(word index, spelling, start, end) of every transcript word, in order."""
        spans: dict[int, list] = {}
        for p in self.phones:
            if p.word_index >= 0:
                span = spans.setdefault(p.word_index, [p.word, p.start, p.end])
                span[2] = p.end
        return [(i, w, s, e) for i, (w, s, e) in sorted(spans.items())]

    def padded(self, duration: float) -> Alignment:
        """The same timeline lasting at least ``duration`` seconds (silence added at the end)."""
        if duration <= self.duration + 1e-6:
            return self
        phones = list(self.phones)
        if phones and phones[-1].phoneme == SIL:
            phones[-1] = Phone(phones[-1].start, duration, SIL)
        else:
            phones.append(Phone(self.duration, duration, SIL))
        return Alignment(tuple(phones), duration, self.warnings)

    def nudged(self, starts: dict[int, float]) -> Alignment:
        """The timeline with words moved: ``{word index: new start in seconds}``. A moved word keeps
        its length and phones; it cannot pass its neighbours nor leave the recording: pushed against
        a word it stops there, and is squeezed if the room left is shorter than it (a word moved
        against one that was not stops at it; one that was not moved is never pushed). Unknown
        indices are ignored, so nudges saved for one bake survive a transcript edit elsewhere."""
        spans = {i: (s, e) for i, _, s, e in self.words()}
        order = sorted(spans)
        moved = dict(spans)
        for k, i in enumerate(order):
            s, e = moved[i]
            if i in starts:
                s, e = float(starts[i]), float(starts[i]) + (e - s)
            lo = moved[order[k - 1]][1] if k else 0.0
            if s < lo:                                    # pushed against the word before
                s, e = lo, e + (lo - s)
            hi = self.duration
            if k + 1 < len(order) and (i in starts or order[k + 1] not in starts):
                nxt = order[k + 1]                        # (a word left alone is not moved by the next one's nudge)
                hi = min(hi, max(starts.get(nxt, spans[nxt][0]), lo))
            if e > hi:                                    # ... or the word after: back off, then squeeze
                s, e = max(lo, s - (e - hi)), hi
            moved[i] = (s, e)
        if moved == spans:
            return self
        words: list[Phone] = []
        for p in self.phones:
            if p.word_index < 0:                  # speech outside any word (imported timing) stays put
                if p.phoneme != SIL:
                    words.append(p)
                continue
            (s0, e0), (s1, e1) = spans[p.word_index], moved[p.word_index]
            scale = (e1 - s1) / (e0 - s0) if e0 > s0 else 0.0
            words.append(Phone(s1 + (p.start - s0) * scale, s1 + (p.end - s0) * scale, p.phoneme, p.word,
                               p.word_index))
        phones: list[Phone] = []
        t = 0.0
        for p in sorted(words, key=lambda q: q.start):
            start = max(p.start, t)
            if p.end - start < 1e-6:
                continue
            if start - t > 1e-6:
                phones.append(Phone(t, start, SIL))
            phones.append(Phone(start, p.end, p.phoneme, p.word, p.word_index))
            t = p.end
        if self.duration - t > 1e-6:
            phones.append(Phone(t, self.duration, SIL))
        return Alignment(tuple(phones), self.duration, self.warnings)
