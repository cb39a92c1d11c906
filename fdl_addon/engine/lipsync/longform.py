"""Aligning a recording block by block, so memory stays bounded and an error stays local.

The recording is cut into blocks in the middle of its longest pauses (see
:func:`.chunking.next_block`), and each block is aligned on its own, in order: only its audible
part (speech plus ``LEAD`` either side) is decoded, through an *open-ended* grammar -- the
transcript's tokens from where the previous block stopped, of which the block must take at least
a few and may take many more than its speech time suggests (``SPREAD``). PocketSphinx picks the
count. Two checks then guard each boundary between blocks:

- the voice-activity detector checks the block's end, because a block ending in a pause must end
  with a real word over speech and a silence over silence: when the closing silence holds speech,
  the block took too few words (align again with at least as many more as that speech suggests);
  when the last word lies mostly over silence, is stretched over the closing pause or squeezed to
  the shortest length, it belongs to the next block (align again with one word fewer);
- the next block's grammar may also begin up to ``RECLAIM`` tokens early (taking back the previous
  block's last words) or one token late (leaving its first word to the previous block), though
  these entries are less likely than the usual one. If the sound says so, the previous block is
  aligned again with those words fewer or more -- provided its own end check agrees -- and the
  block keeps what it found from the corrected token (else it is aligned again from the usual one).

So a wrong count costs at most a word or two near one boundary and cannot push the rest of the
recording out of step. PocketSphinx's silence model can also swallow seconds of speech *inside*
a block (continuous espeak-ng speech does that to it): a block whose speech has no pause, or whose
pass put silence over speech, is decoded with a strict silence probability. A block without any
pause to end at (unbroken speech) ends at its quietest moment instead, its grammar must then end
with a word, and it keeps only the words that end ``COMMIT_MARGIN`` before its end; the next block
starts after them. The last block takes all remaining tokens.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import decoder as sphinx
from .audio import ALIGN_RATE as RATE
from .audio import Audio, to_pcm16
from .chunking import FRAME, Activity, audible, next_block
from .decoder import Token, count_words
from .timeline import SIL

LEAD = 0.2                 # seconds of the pauses around a block's speech that are decoded too
SPREAD = (0.5, 1.6)        # a block takes between these multiples of its expected token count
EXTRA = 4                  # ... plus this many
COMMIT_MARGIN = 0.6        # a block cut inside speech keeps the words ending this long before its end
LEFT_OVER = 0.2            # seconds of speech in a block's closing silence that mean words are missing
#: The last word of a block belongs to the next one when less of it than this is speech (from its
#: first speech frame on), or when it ends in a silent stretch this long.
LAST_WORD_SPEECH, LAST_WORD_GAP = 0.5, 0.2
RECLAIM = 3                # a block may take back up to this many tokens from the one before
RETRIES = 3                # passes with more words for a block that left speech over
SWALLOWED = 0.3            # seconds of speech inside a pass's silences that call for strict silence


@dataclass
class _Block:
    """One aligned block: where its audio is and which tokens and placed phones it holds."""

    a: float                   # decoded audio [a, b] in seconds
    b: float
    pcm: bytes
    pos: int                   # first token
    used: int                  # tokens taken
    placed_from: int           # its first entry in the placed list
    scores_from: int
    next_start: float          # where the next block starts
    ends: str                  # "pause", "cut" (inside speech) or "last" (the recording's end)


def _left_over(seg, start: float, act: Activity) -> float:
    """Seconds of speech in the silence closing a word pass."""
    last = max((last for label, _, last in seg if label != SIL), default=-1)
    return act.speech_between(start + (last + 1) * FRAME, start + (seg[-1][2] + 1) * FRAME)


def _verdict(seg, window: list[Token], start: float, act: Activity, ends: str = "pause") -> int:
    """+1: speech is left in the silence closing the block (too few words); -1: the block's last
    word is not there -- from its first speech frame on it is mostly silent, or it is stretched
    over the closing pause, or squeezed to the shortest length (a word may begin in silence:
    PocketSphinx likes to start a stop's closure early); 0: the end looks right. A block cut inside
    speech is checked for the +1 only."""
    words = [(first, last) for label, first, last in seg if label != SIL]
    if not words or _left_over(seg, start, act) >= LEFT_OVER:
        return 1
    if ends != "pause":
        return 0
    first, last = words[-1]
    a = int(round(start / FRAME)) + first
    b = a + last - first + 1
    speech = np.flatnonzero(act.speech[a:b])
    phones = len(window[len(words) - 1].phones)
    if not len(speech) or last - first + 1 <= sphinx.MIN_PHONE_FRAMES * phones:
        return -1
    heard, trailing = b - a - speech[0], (b - a - 1 - speech[-1]) * FRAME
    return -1 if len(speech) < LAST_WORD_SPEECH * heard or trailing >= LAST_WORD_GAP else 0


def _swallowed(seg, start: float, act: Activity) -> float:
    """Seconds of speech inside a word pass's silences, but for the closing one."""
    last = max((i for i, (label, _, _) in enumerate(seg) if label != SIL), default=-1)
    return sum(act.speech_between(start + first * FRAME, start + (end + 1) * FRAME)
               for label, first, end in seg[:last] if label == SIL)


def _first_pass(window: list[Token], pcm: bytes, least: int | None, start: float, act: Activity,
                ends: str = "pause", entries=(0,), usual: int = 0):
    """(decoder, segmentation) of the word pass, or None when no path exists. Where the block's
    speech has no pause, with strict silence; else with the usual one, and again strict when its
    silences swallow speech. A block cut inside speech must end with a word (see
    :func:`.decoder.word_pass`)."""
    usual_silence, strict = sphinx.SILENCE_PROB, sphinx.STRICT_SILENCE_PROB
    if not act.has_pause(start, start + len(pcm) / (2 * RATE)):
        return _first_pass_at(window, pcm, least, ends, entries, usual, strict)
    found = _first_pass_at(window, pcm, least, ends, entries, usual, usual_silence)
    if found is None or _swallowed(found[1], start, act) < SWALLOWED:
        return found
    tight = _first_pass_at(window, pcm, least, ends, entries, usual, strict)
    if tight is not None and _swallowed(tight[1], start, act) < _swallowed(found[1], start, act):
        return tight
    # the decoder now holds the refused strict pass: decode the first choice again
    return _first_pass_at(window, pcm, least, ends, entries, usual, usual_silence)


def _first_pass_at(window, pcm, least, ends, entries, usual, silence):
    """The word pass with one silence probability, trying the wider beam if the first finds no
    path (the decoder then holds its hypothesis)."""
    for beam in sphinx.BEAMS:
        dec = sphinx.decoder(beam)
        seg = sphinx.word_pass(dec, window, pcm, least, entries, usual, ends != "cut", silence)
        if seg is not None:
            return dec, seg
    return None


def _corrected(window: list[Token], pcm: bytes, seg, start: float, act: Activity, rate: float, ends: str):
    """A word pass whose end passes the check, after a first one that failed it, or None. Too
    many words: one fewer. Too few: at least as many more as the speech left over suggests,
    up to ``RETRIES`` times."""
    count, verdict = count_words(seg), _verdict(seg, window, start, act, ends)
    if verdict < 0:
        retry = _first_pass(window[:count - 1], pcm, None, start, act, ends) if count > 1 else None
        return retry if retry is not None and _verdict(retry[1], window, start, act, ends) == 0 else None
    for _ in range(RETRIES):
        if count >= len(window):
            return None
        more = _expected(window, count, _left_over(seg, start, act) * rate)
        retry = _first_pass(window, pcm, min(count + max(1, int(0.7 * more)), len(window)), start, act, ends)
        if retry is None:
            return None
        seg = retry[1]
        count, verdict = count_words(seg), _verdict(seg, window, start, act, ends)
        if verdict <= 0:
            return retry if verdict == 0 else None
    return None


def _decode(window: list[Token], pcm: bytes, least: int | None, start: float, act: Activity, rate: float,
            ends: str, entries=(0,), usual: int = 0):
    """Word and phone passes over one block: (entry, phones) or None. Unless the block is the last,
    its end is verified and the count corrected (see the module doc); phones count tokens from the
    entry. ``rate``: phones per second of speech."""
    found = _first_pass(window, pcm, least, start, act, ends, entries, usual)
    if found is None:
        return None
    dec, seg = found
    entry = sphinx.entry_of(seg, window, entries)
    window = window[entry:]
    if ends != "last" and _verdict(seg, window, start, act, ends) != 0:
        better = _corrected(window, pcm, seg, start, act, rate, ends)
        if better is not None:
            dec, seg = better
        else:              # the decoder now holds a refused retry: decode the first choice again
            least = None if least is None else max(1, least - entry)
            dec, seg = _first_pass(window, pcm, least, start, act, ends)
    count = count_words(seg)
    phones = sphinx.phone_pass(dec, window[:count], pcm)
    if phones is None:                   # the phone pass lost its path: both passes, wider beam
        dec = sphinx.decoder(sphinx.BEAMS[-1])
        strict = not act.has_pause(start, start + len(pcm) / (2 * RATE))
        silence = sphinx.STRICT_SILENCE_PROB if strict else sphinx.SILENCE_PROB
        if sphinx.word_pass(dec, window[:count], pcm, None, silence_prob=silence) is not None:
            phones = sphinx.phone_pass(dec, window[:count], pcm)
    return None if phones is None else (entry, phones)


def _expected(tokens: list[Token], pos: int, phones: float) -> int:
    """How many tokens from ``pos`` hold about ``phones`` phones (at least one)."""
    total = 0
    for k in range(pos, len(tokens)):
        total += len(tokens[k].phones)
        if total >= phones:
            return k - pos + 1
    return len(tokens) - pos


def _commit(phones, start: float, end: float):
    """For a block cut inside speech: the phones of the tokens ending ``COMMIT_MARGIN`` before its
    end, and where the next block starts (None if there are fewer than two such tokens)."""
    limit = end - COMMIT_MARGIN
    stops: dict[int, float] = {}
    for _, first, frames, k, _ in phones:
        if k >= 0:
            stops[k] = start + (first + frames) * FRAME
    kept = [k for k in sorted(stops) if stops[k] <= limit]
    if len(kept) < 2:
        return None
    keep = kept[-1]
    cut = max(i for i, p in enumerate(phones) if p[3] == keep) + 1
    return phones[:cut], round(stops[keep], 2)


class _Aligner:
    """The block loop of :func:`align_blocks` and what it has placed so far."""

    def __init__(self, audio: Audio, tokens: list[Token], act: Activity, gain: float, max_chunk: float,
                 phones_per_second: float, spread):
        self.audio, self.tokens, self.act, self.gain = audio, tokens, act, gain
        self.max_chunk, self.rate, self.spread = max_chunk, phones_per_second, spread
        self.placed: list[tuple[str, float, float, int]] = []
        self.scores: list[tuple[int, int]] = []
        self.problems: list[str] = []

    def _place(self, block: _Block, phones) -> None:
        """Add a block's phones (token offsets from ``block.pos``) and count its tokens."""
        used = 0
        for label, first, frames, k, score in phones:
            s = block.a + first * FRAME + sphinx.FRAME_DELAY
            e = min(s + frames * FRAME, block.next_start + sphinx.FRAME_DELAY)
            self.placed.append((label, s, e, -1 if k < 0 else block.pos + k))
            if k >= 0:
                used = max(used, k + 1)
                self.scores.append((score, frames))
        block.used = used

    def _redo(self, block: _Block, count: int) -> bool:
        """Align an already placed block again with exactly ``count`` tokens, if its end check
        accepts that; True when it was replaced."""
        window = self.tokens[block.pos:block.pos + count]
        found = _first_pass(window, block.pcm, None, block.a, self.act, block.ends)
        if found is None or _verdict(found[1], window, block.a, self.act, block.ends) != 0:
            return False
        phones = sphinx.phone_pass(found[0], window, block.pcm)
        if phones is None:
            return False
        del self.placed[block.placed_from:], self.scores[block.scores_from:]
        self._place(block, phones)
        return True

    def _decode_block(self, block: _Block, window: list[Token], least: int | None, previous: _Block | None):
        """The phones of a block (token offsets from ``block.pos``), or None. Where the block after
        a checked one may begin a few tokens early or one late and does, the previous block is
        aligned again and ``block.pos`` moves (see the module doc). A grammar with several entries
        that finds no path is followed by one with the usual entry only."""
        tokens, pos = self.tokens, block.pos
        after_pause = previous is not None and previous.ends == "pause"
        back = min(RECLAIM, previous.used - 1, pos) if after_pause else 0
        if back <= 0 or len(window) < 2:
            result = _decode(window, block.pcm, least, block.a, self.act, self.rate, block.ends)
            return None if result is None else result[1]
        wider = None if least is None else least + back
        result = _decode(tokens[pos - back:pos + len(window)], block.pcm, wider, block.a, self.act, self.rate,
                         block.ends, tuple(range(back + 2)), back)
        shift = 0 if result is None else result[0] - back
        if result is not None and not shift:
            return result[1]
        if shift and self._redo(previous, previous.used + shift):
            block.pos = pos + shift
            block.placed_from, block.scores_from = len(self.placed), len(self.scores)
            return result[1]                # its phones count from the entry: the corrected token
        result = _decode(window, block.pcm, least, block.a, self.act, self.rate, block.ends)
        return None if result is None else result[1]

    def run(self):
        tokens, act, duration = self.tokens, self.act, self.audio.duration
        pos, start, previous = 0, 0.0, None
        while start < duration - FRAME and pos < len(tokens):
            end, at_pause = next_block(act, start, duration, self.max_chunk)
            last = end >= duration
            span = audible(act, start, end, LEAD)
            if span is None and not last:
                start = end
                continue
            a, b = span or (start, end)
            rate = self.audio.rate
            pcm = to_pcm16(self.audio.samples[int(round(a * rate)):int(round(b * rate))], self.gain)
            ends = "last" if last else "pause" if at_pause else "cut"
            block = _Block(a, b, pcm, pos, 0, len(self.placed), len(self.scores), end, ends)
            expected = _expected(tokens, pos, act.speech_between(a, b) * self.rate)
            if last:
                window, least = tokens[pos:], None
            else:
                stop = pos + int(np.ceil(SPREAD[1] * expected)) + EXTRA
                window = tokens[pos:stop if len(tokens) - stop > EXTRA else len(tokens)]
                least = max(1, int(SPREAD[0] * expected) - 1)
            phones = self._decode_block(block, window, least, previous)
            pos = block.pos
            if phones is None:
                share = window if last else window[:expected]
                self.problems.append(f"no acoustic match for the words between {a:.1f} s and {b:.1f} s")
                self.placed += [(ph, s, e, pos + k) for ph, s, e, k in self.spread(share, a, b)]
                pos += len(share)
                start, previous = end, None
                continue
            if not at_pause and not last:
                committed = _commit(phones, a, b)
                if committed is not None:
                    phones, block.next_start = committed
            self._place(block, phones)
            pos += block.used
            start, previous = block.next_start, block
        if pos >= len(tokens) and act.speech_between(start, duration) > 1.0:
            self.problems.append(f"speech after the last word, from {start:.1f} s")
        return self.placed, self.scores, self.problems, pos


def align_blocks(audio: Audio, tokens: list[Token], act: Activity, gain: float, max_chunk: float,
                 phones_per_second: float, spread):
    """Align ``tokens`` to ``audio`` block by block.

    Returns (placed, scores, problems, used): placed phones (label, start, end, token index or -1)
    in seconds, the (score, frames) of every speech phone, what looked wrong, and how many tokens
    were placed (the rest found no audio). ``spread(window, start, end)`` places tokens where no
    acoustic path exists."""
    return _Aligner(audio, tokens, act, gain, max_chunk, phones_per_second, spread).run()
