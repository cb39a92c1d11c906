"""The result of an alignment: phonemes in time, each tied to its transcript word."""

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
