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
  aligned again with those words fewer or more, and the block from its usual entry too; the pair
  keeps the reading whose word passes score better over both blocks' audio, provided the previous
  block's own end check agrees to words fewer (words more come back on the scores alone: in noise
  the detector takes a real word's weak end for silence, and the end check then gives it away).
  The entry alone was not enough: on real speech a line's last word was taken over by the next
  block, squeezed into the silence before the next line, while the word before it stretched over
  its sound.

So a wrong count costs at most a word or two near one boundary and cannot push the rest of the
recording out of step. PocketSphinx's silence model can also swallow seconds of speech *inside*
a block (continuous espeak-ng speech does that to it): a block whose speech has no pause, or whose
pass put silence over speech, is decoded with a strict silence probability. A block without any
pause to end at (unbroken speech) ends at its quietest moment instead, its grammar must then end
with a word, and it keeps only the words that end ``COMMIT_MARGIN`` before its end; the next block
starts after them. The last block takes all remaining tokens.

In a recording of ``LONG_RECORDING`` seconds or more, a block that ends in a pause gets its phones
from a job (:mod:`.phone_worker`) that a second process runs while this one goes on with the next
blocks' word passes (:mod:`.phone_jobs`); a job is sent once the next block can no longer take it
back, and the phones are placed when every block is done. A shorter recording, and a block cut
inside speech (whose phones decide where the next block starts), has its phone pass right away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import decoder as sphinx
from .audio import ALIGN_RATE as RATE
from .audio import Audio, to_pcm16
from .chunking import FRAME, Activity, audible, next_block
from .decoder import Token, count_words
from .timeline import SIL

if TYPE_CHECKING:
    from .phone_jobs import PhoneJobs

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


#: Recordings at least this long have the phone passes of their blocks that end in a pause run
#: as jobs beside the word passes (:mod:`.phone_jobs`); shorter ones have them right away.
LONG_RECORDING = 30.0


@dataclass
class _Block:
    """One aligned block: where its audio is, which tokens it holds and how it finds its phones."""

    a: float                   # decoded audio [a, b] in seconds
    b: float
    pcm: bytes
    pos: int                   # first token
    next_start: float          # where the next block starts
    ends: str                  # "pause", "cut" (inside speech) or "last" (the recording's end)
    used: int = 0              # tokens taken
    score: float = 0.0         # its word pass's path score (log)
    phones: list | None = None  # its phones (token offsets from pos), or ...
    job: tuple | None = None   # ... the job that finds them
    number: int | None = None  # that job's number once it is sent


@dataclass(frozen=True)
class _Pass:
    """What both passes over a block found: where it entered its grammar, how many tokens it took,
    the word pass's path score, and the phones or the job that finds them."""

    entry: int
    count: int
    score: float
    phones: list | None
    job: tuple | None


def _score(dec) -> float:
    """The log path score of the word pass ``dec`` holds (PocketSphinx gives it exponentiated)."""
    return math.log(max(dec.hyp().score, 1e-300))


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
    many words: one fewer. Too few: at least as many more as the speech left over suggests, up to
    ``RETRIES`` times; once a retry has taken too many (its last word squeezed into the closing
    pause), the grammar may end anywhere between the counts known too few and too many."""
    count, verdict = count_words(seg), _verdict(seg, window, start, act, ends)
    if verdict < 0:
        retry = _first_pass(window[:count - 1], pcm, None, start, act, ends) if count > 1 else None
        return retry if retry is not None and _verdict(retry[1], window, start, act, ends) == 0 else None
    fewest, most = count + 1, len(window)        # the counts still possible
    for _ in range(RETRIES):
        if fewest > most:
            return None
        least = fewest
        if most == len(window):                  # no retry has taken too many yet
            least = min(count + max(1, int(0.7 * _expected(window, count, _left_over(seg, start, act) * rate))),
                        most)
        retry = _first_pass(window[:most], pcm, least, start, act, ends)
        if retry is None:
            return None
        seg = retry[1]
        count, verdict = count_words(seg), _verdict(seg, window, start, act, ends)
        if verdict == 0:
            return retry
        if verdict < 0:
            most = count - 1
        else:
            fewest = count + 1
    return None


def _decode(window: list[Token], pcm: bytes, least: int | None, start: float, act: Activity, rate: float,
            ends: str, entries=(0,), usual: int = 0):
    """The word pass over one block: (entry, decoder holding it, token count) or None. Unless the
    block is the last, its end is verified and the count corrected (see the module doc).
    ``rate``: phones per second of speech."""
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
    return entry, dec, count_words(seg)


def _phones(dec, window: list[Token], pcm: bytes, start: float, act: Activity):
    """The phone pass after the word pass ``dec`` holds (through ``window``), or where it loses its
    path :func:`_phones_afresh`."""
    phones = sphinx.phone_pass(dec, window, pcm)
    return phones if phones is not None else _phones_afresh(window, pcm, start, act)


def _phones_afresh(window: list[Token], pcm: bytes, start: float, act: Activity):
    """Both passes through exactly ``window``, with the wider beam: the phones, or None."""
    dec = sphinx.decoder(sphinx.BEAMS[-1])
    strict = not act.has_pause(start, start + len(pcm) / (2 * RATE))
    silence = sphinx.STRICT_SILENCE_PROB if strict else sphinx.SILENCE_PROB
    if sphinx.word_pass(dec, window, pcm, None, silence_prob=silence) is None:
        return None
    return sphinx.phone_pass(dec, window, pcm)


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
    """The block loop of :func:`align_blocks` and what it has aligned so far."""

    def __init__(self, audio: Audio, tokens: list[Token], act: Activity, gain: float, max_chunk: float,
                 phones_per_second: float, spread, jobs: PhoneJobs | None):
        self.audio, self.tokens, self.act, self.gain = audio, tokens, act, gain
        self.max_chunk, self.rate, self.spread, self.jobs = max_chunk, phones_per_second, spread, jobs
        self.done: list[_Block | list] = []          # in order: blocks, and spread tokens' placed phones
        self.problems: list[str] = []

    def _aligned(self, block: _Block, window: list[Token], least: int | None, entries=(0,), usual: int = 0):
        """Both passes over a block from ``window`` (see :func:`_decode`), or None."""
        found = _decode(window, block.pcm, least, block.a, self.act, self.rate, block.ends, entries, usual)
        if found is None:
            return None
        entry, dec, count = found
        return self._pass(block, dec, window[entry:entry + count], entry)

    def _again(self, block: _Block, count: int, checked: bool = True):
        """The word pass over an aligned block again with exactly ``count`` tokens: (decoder holding
        it, those tokens), or None when no path exists or (``checked``) its end check refuses that."""
        window = self.tokens[block.pos:block.pos + count]
        found = _first_pass(window, block.pcm, None, block.a, self.act, block.ends)
        if found is None or (checked and _verdict(found[1], window, block.a, self.act, block.ends) != 0):
            return None
        return found[0], window

    def _pass(self, block: _Block, dec, window: list[Token], entry: int = 0):
        """What the word pass ``dec`` holds (through ``window``) gives a block: a :class:`_Pass` with
        the phones or -- for a block of a long recording that ends in a pause -- the job that finds
        them; None when the phone pass finds no path."""
        score = _score(dec)
        if self.jobs is not None and block.ends != "cut":
            return _Pass(entry, len(window), score, None, sphinx.job(dec, window, block.pcm))
        phones = _phones(dec, window, block.pcm, block.a, self.act)
        return None if phones is None else _Pass(entry, len(window), score, phones, None)

    def _decode_block(self, block: _Block, window: list[Token], least: int | None, previous: _Block | None):
        """:meth:`_aligned` for a block. The block after a checked one may begin a few tokens early
        or one late (see the module doc); where it does, the previous block is aligned again with
        those tokens fewer or more, and the pair keeps whichever of the two readings scores better
        over both blocks' audio (the block from its usual entry is decoded for that). A grammar
        with several entries that finds no path is followed by one with the usual entry only."""
        tokens, pos = self.tokens, block.pos
        after_pause = previous is not None and previous.ends == "pause"
        back = min(RECLAIM, previous.used - 1, pos) if after_pause else 0
        if back <= 0 or len(window) < 2:
            return self._aligned(block, window, least)
        wider = None if least is None else least + back
        moved = self._aligned(block, tokens[pos - back:pos + len(window)], wider, tuple(range(back + 2)), back)
        shift = 0 if moved is None else moved.entry - back
        if not shift:
            return moved if moved is not None else self._aligned(block, window, least)
        usual = self._aligned(block, window, least)
        # A word the previous block's end check gave away comes back on the scores alone: in noise
        # the detector takes a real word's weak end for silence.
        again = self._again(previous, previous.used + shift, checked=shift < 0)
        if again is None or (usual is not None and _score(again[0]) + moved.score <= previous.score + usual.score):
            return usual
        replaced = self._pass(previous, *again)
        if replaced is None:
            return usual
        previous.used, previous.score = replaced.count, replaced.score
        previous.phones, previous.job = replaced.phones, replaced.job
        block.pos = pos + shift
        return moved                        # its token count starts at the entry: the corrected token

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
            block = _Block(a, b, pcm, pos, end, "last" if last else "pause" if at_pause else "cut")
            expected = _expected(tokens, pos, act.speech_between(a, b) * self.rate)
            if last:
                window, least = tokens[pos:], None
            else:
                stop = pos + int(np.ceil(SPREAD[1] * expected)) + EXTRA
                window = tokens[pos:stop if len(tokens) - stop > EXTRA else len(tokens)]
                least = max(1, int(SPREAD[0] * expected) - 1)
            result = self._decode_block(block, window, least, previous)
            self._send(previous)            # it can no longer be aligned again
            pos = block.pos
            if result is None:
                share = window if last else window[:expected]
                self.done.append(self._spread_out(share, pos, a, b))
                pos += len(share)
                start, previous = end, None
                continue
            block.used, block.score, block.phones, block.job = result.count, result.score, result.phones, result.job
            if block.ends == "cut":
                committed = _commit(block.phones, a, b)
                if committed is not None:
                    block.phones, block.next_start = committed
                    block.used = 1 + max(k for *_, k, _ in block.phones)
            self.done.append(block)
            pos += block.used
            start, previous = block.next_start, block
        self._send(previous)
        if pos >= len(tokens) and act.speech_between(start, duration) > 1.0:
            self.problems.append(f"speech after the last word, from {start:.1f} s")
        return *self._placed(), self.problems, pos

    def _spread_out(self, window: list[Token], pos: int, a: float, b: float) -> list:
        """The placed phones of tokens (the first at ``pos``) that found no acoustic path, spread
        over [a, b], and the problem noted."""
        self.problems.append(f"no acoustic match for the words between {a:.1f} s and {b:.1f} s")
        return [(ph, s, e, pos + k) for ph, s, e, k in self.spread(window, a, b)]

    def _send(self, block: _Block | None) -> None:
        if block is not None and block.job is not None and block.number is None:
            block.number = self.jobs.add(block.job)

    def _placed(self):
        """The placed phones (label, start, end, token index or -1) in seconds and the (score,
        frames) of every speech phone, block after block, once every job has its phones."""
        rows = self.jobs.results() if self.jobs is not None else []
        placed, scores = [], []
        for block in self.done:
            if isinstance(block, list):
                placed += block
                continue
            phones = block.phones
            if block.number is not None:
                window = self.tokens[block.pos:block.pos + block.used]
                phones = sphinx.phones_of(rows[block.number], window)
                if phones is None:
                    phones = _phones_afresh(window, block.pcm, block.a, self.act)
                if phones is None:
                    placed += self._spread_out(window, block.pos, block.a, block.b)
                    continue
            for label, first, frames, k, score in phones:
                s = block.a + first * FRAME + sphinx.FRAME_DELAY
                e = min(s + frames * FRAME, block.next_start + sphinx.FRAME_DELAY)
                placed.append((label, s, e, -1 if k < 0 else block.pos + k))
                if k >= 0:
                    scores.append((score, frames))
        return placed, scores


def align_blocks(audio: Audio, tokens: list[Token], act: Activity, gain: float, max_chunk: float,
                 phones_per_second: float, spread):
    """Align ``tokens`` to ``audio`` block by block.

    Returns (placed, scores, problems, used): placed phones (label, start, end, token index or -1)
    in seconds, the (score, frames) of every speech phone, what looked wrong, and how many tokens
    were placed (the rest found no audio). ``spread(window, start, end)`` places tokens where no
    acoustic path exists."""
    jobs = None
    if audio.duration >= LONG_RECORDING:
        from .phone_jobs import PhoneJobs  # (its process and threads: not for short lines)
        jobs = PhoneJobs(sphinx.JOB_SETTINGS)
    try:
        return _Aligner(audio, tokens, act, gain, max_chunk, phones_per_second, spread, jobs).run()
    finally:
        if jobs is not None:
            jobs.close()
