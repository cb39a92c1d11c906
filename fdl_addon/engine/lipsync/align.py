"""Forced alignment of a transcript to speech with PocketSphinx 5: words and phonemes in time.

Per chunk of audio (see :mod:`.chunking`) two PocketSphinx passes run: a finite-state grammar that
is the chain of transcript tokens (optional silence between them) finds the words, then
``set_alignment`` finds the phones inside them. Settings that matter, checked on espeak-ng speech:
``bestpath=False`` (the lattice pass can lose the tail of a sentence), much wider beams than the
recognition defaults, above all ``wbeam`` -- with the default word-exit beam a word ending in a
stop before a pause ("jumped.") is pruned and the rest of the sentence is explained as silence --
and no noise fillers ("+SPN+" is a garbage model that swallows speech).

Every transcript word ends up in the result, in order: each grammar must pass through all of its
words, a word the audio lacks gets squeezed to PocketSphinx's minimum (30 ms a phone), and where no
path exists the words are spread over the speech proportionally. A long recording is cut at pauses
into chunks of at most 20 s; a chunk gets the words its speech time suggests plus a few, keeps its
alignment only up to a pause well before its end, and the next chunk starts there. (A grammar that
may end after any word does not work: the silence model then absorbs whole phrases.) A transcript
that does not fit the audio raises a :class:`TranscriptMismatchWarning` (Python ``warnings``) and
the best alignment found is still returned.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .audio import Audio, pcm_gain, read_wav, to_pcm16
from .chunking import FRAME, MAX_CHUNK, MIN_CHUNK, MIN_PAUSE, Activity, activity, next_cut
from .pronounce import pronunciations
from .refine import refine_pause_edges
from .text import Word, read_transcript
from .timeline import SIL, Alignment, Phone

#: Beams of the normal pass and of the retry; PocketSphinx's recognition defaults are 1e-48/7e-29.
BEAMS = (1e-100, 1e-200)
_FILLER = re.compile(r"^(<.*>|\[.*\]|\+.*\+|SIL)$")
_MIN_PHONE = 3                       # PocketSphinx frames per phone at least (3-state HMMs)
#: Optional silence between words; the noise fillers are left out on purpose: "+SPN+" is a garbage
#: model for speech and absorbed whole phrases of synthetic speech that way.
SILENCE_PROB = 0.005
#: PocketSphinx frame k is analysed over a 25.6 ms window starting at k * 10 ms, so a change
#: between frames k-1 and k happened about 7.8 ms after k * 10 ms.
FRAME_DELAY = 0.0078
#: A chunk commits its words only up to a pause this many seconds before its end.
COMMIT_MARGIN = 2.5
#: Mean PocketSphinx phone score per frame below which the words fit the sound poorly.
MISMATCH_SCORE = -60.0


class TranscriptMismatchWarning(UserWarning):
    """The transcript does not seem to be what the recording says; the alignment is a guess."""


@dataclass(frozen=True)
class _Token:
    text: str                        # spoken token as the decoder knows it
    word_index: int
    phones: tuple[str, ...]          # main pronunciation (for estimates and fallbacks)


@lru_cache(maxsize=2)
def _decoder(beam: float):
    from pocketsphinx import Decoder  # imported late: the rest of the engine must not need it
    return Decoder(lm=None, loglevel="FATAL", bestpath=False, beam=beam, wbeam=beam, pbeam=beam,
                   fsgusefiller=False)


def _tokens(words: list[Word]) -> list[_Token]:
    out = []
    for index, word in enumerate(words):
        for spoken in word.spoken:
            prons = pronunciations(spoken, word.upper)
            out.append(_Token(spoken, index, prons[0]))
    return out


def _register(decoder, tokens: list[_Token]) -> None:
    """Give the decoder pronunciations for tokens its dictionary lacks."""
    for t in {t.text: t for t in tokens}.values():
        if decoder.lookup_word(t.text) is None:
            decoder.add_word(t.text, " ".join(t.phones), True)


def _base(name: str) -> str:
    return name[:name.index("(")] if name.endswith(")") and "(" in name else name


def _word_pass(decoder, window: list[_Token], pcm: bytes) -> list[tuple[str, int, int]] | None:
    """First pass: (word or SIL, first frame, last frame) through the chain grammar, or None."""
    n = len(window)
    fsg = decoder.create_fsg("lipsync", 0, n, [(j, j + 1, 1.0, window[j].text) for j in range(n)])
    fsg.add_silence("<sil>", -1, SILENCE_PROB)
    decoder.add_fsg("lipsync", fsg)
    decoder.activate_search("lipsync")
    decoder.start_utt()
    decoder.process_raw(pcm, full_utt=True)
    decoder.end_utt()
    if decoder.hyp() is None or decoder.seg() is None:
        return None
    return [(SIL if _FILLER.match(_base(s.word)) else _base(s.word), s.start_frame, s.end_frame)
            for s in decoder.seg()]


def _phone_pass(decoder, window: list[_Token], pcm: bytes):
    """Second pass after a successful first: (phone, start frame, frames, token offset or -1,
    score) for the chunk, or None."""
    try:
        decoder.set_alignment()
    except RuntimeError:
        return None
    decoder.start_utt()
    decoder.process_raw(pcm, full_utt=True)
    decoder.end_utt()
    phones, k = [], 0
    for word in decoder.get_alignment():
        name = _base(word.name)
        filler = bool(_FILLER.match(name))
        if not filler and (k >= len(window) or name != window[k].text):
            return None
        for p in word:
            label = SIL if filler or _FILLER.match(p.name) else p.name
            phones.append((label, p.start, p.duration, -1 if filler else k, p.score))
        k += 0 if filler else 1
    return phones if k else None


def _decode_chunk(window: list[_Token], pcm: bytes):
    """Both passes, retried with the wider beam; None when no path exists."""
    for beam in BEAMS:
        decoder = _decoder(beam)
        _register(decoder, window)
        if _word_pass(decoder, window, pcm) is not None:
            result = _phone_pass(decoder, window, pcm)
            if result is not None:
                return result
    return None


def _window_size(tokens: list[_Token], pcm: bytes, start: float, end: float, act: Activity,
                 expected: int) -> int:
    """How many of ``tokens`` a chunk that is not the last holds, by trying first passes: no path
    means too many words (the extra ones cannot be squeezed in), speech aligned as pause means too
    few. Starts from the count the chunk's speech time suggests."""
    lo, hi = 1, len(tokens)
    count = min(max(expected, 1), hi)
    best = None
    for _ in range(6):
        decoder = _decoder(BEAMS[0])
        _register(decoder, tokens[:count])
        seg = _word_pass(decoder, tokens[:count], pcm)
        if seg is None:
            hi = count - 1
        else:
            lost = sum(act.speech_between(start + a * FRAME, start + (b + 1) * FRAME)
                       for w, a, b in seg if w == SIL)
            if best is None or lost < best[1] - 0.2:
                best = (count, lost)
            if lost < max(0.5, 0.1 * act.speech_between(start, end)):
                return count
            lo = count + 1
        if lo > hi:
            break
        count = (lo + hi) // 2 if best is None or hi < len(tokens) else min(hi, int(count * 1.3) + 3)
    return best[0] if best else min(max(expected, 1), len(tokens))


def _spread(window: list[_Token], start: float, end: float, act: Activity) -> list[tuple]:
    """Fallback: place tokens over the speech frames of [start, end] in proportion to their phones
    (evenly over the whole span when it has fewer speech frames than phones)."""
    total = sum(len(t.phones) for t in window)
    a, b = int(round(start / FRAME)), int(round(end / FRAME))
    frames = np.flatnonzero(act.speech[a:b]) + a
    out, n = [], 0
    for k, tok in enumerate(window):
        for ph in tok.phones:
            if len(frames) >= total:
                lo, hi = frames[n * len(frames) // total], frames[(n + 1) * len(frames) // total - 1] + 1
                s, e = lo * FRAME, hi * FRAME
            else:
                s, e = start + n * (end - start) / total, start + (n + 1) * (end - start) / total
            out.append((ph, s, e, k))
            n += 1
    return out


def _commit_point(result, start: float, end: float) -> tuple[int, float] | None:
    """Where a chunk that is not the last stops trusting its alignment: (index of the first phone
    not kept, the time the next chunk starts) -- the middle of the last pause at least
    ``COMMIT_MARGIN`` before the chunk's end and before any words squeezed at the end (the window
    may hold more words than the chunk says), else the start of its last full-length word. The
    words after it are aligned again with the next chunk."""
    spans: dict[int, list[int]] = {}                    # token -> [first phone index, start, stop, phones]
    for i, (_, first, frames, k, _) in enumerate(result):
        if k < 0:
            continue
        span = spans.setdefault(k, [i, first, first, 0])
        span[2], span[3] = first + frames, span[3] + 1
    limit = end - COMMIT_MARGIN
    for k in sorted(spans, reverse=True):               # the run of squeezed words at the end
        i, first, stop, n_phones = spans[k]
        if stop - first > _MIN_PHONE * n_phones + 1:
            break
        limit = min(limit, start + first * FRAME - 0.1)
    for i in range(len(result) - 1, 0, -1):
        label, first, frames, k, _ = result[i]
        middle = start + (first + frames / 2) * FRAME
        if label == SIL and frames * FRAME >= MIN_PAUSE and start + 1.0 <= middle <= limit:
            return i + 1, round(middle, 2)
    full = [k for k in sorted(spans) if start + spans[k][2] * FRAME <= limit + COMMIT_MARGIN]
    if len(full) < 2:
        return None
    i, first = spans[full[-1]][:2]
    return i, round(start + first * FRAME, 2)


def _speech_in_pauses(result, start: float, act: Activity) -> float:
    """Seconds the voice-activity detector calls speech inside the chunk's aligned pauses."""
    total = 0.0
    for label, first, frames, _, _ in result:
        if label == SIL:
            total += act.speech_between(start + first * FRAME, start + (first + frames) * FRAME)
    return total


def align(audio: Audio, words: list[Word], text_path: str | os.PathLike | None = None,
          max_chunk: float = MAX_CHUNK) -> Alignment:
    """Align ``words`` to ``audio``; warns (TranscriptMismatchWarning) when they do not match.

    Recordings longer than ``max_chunk`` seconds are aligned chunk by chunk (bounded memory)."""
    tokens = _tokens(words)
    act = activity(audio.samples, audio.rate)
    duration = audio.duration
    gain = pcm_gain(audio.samples)
    speech_total = max(float(act.speech.sum()) * FRAME, FRAME)
    phones_per_second = sum(len(t.phones) for t in tokens) / speech_total
    problems: list[str] = []
    placed: list[tuple[str, float, float, int]] = []       # phone, start, end, token index
    scores: list[tuple[int, int]] = []                      # (score, frames) of speech phones
    pos, start = 0, 0.0
    while start < duration - FRAME:
        end = next_cut(act, start, duration, max_chunk, min(MIN_CHUNK, max_chunk / 2))
        last = end >= duration
        if pos >= len(tokens):
            if act.speech_between(start, duration) > 1.0:
                problems.append(f"speech after the last word, from {start:.1f} s")
            break
        expected = act.speech_between(start, end) * phones_per_second
        cum = np.cumsum([len(t.phones) for t in tokens[pos:]])
        a, b = int(round(start * audio.rate)), int(round(end * audio.rate))
        pcm = to_pcm16(audio.samples[a:b], gain)
        if last:
            window = tokens[pos:]
        else:
            guess = int(np.searchsorted(cum, expected)) + 1
            window = tokens[pos:pos + _window_size(tokens[pos:], pcm, start, end, act, guess)]
        result = _decode_chunk(window, pcm)
        if result is None:
            if not last:        # unplaceable: give this chunk its share of the words by speech time
                share = act.speech_between(start, end) / speech_total * len(tokens)
                window = window[:max(1, int(round(share)))]
            problems.append(f"no acoustic match for the words between {start:.1f} s and {end:.1f} s")
            placed += [(ph, s, e, pos + k) for ph, s, e, k in _spread(window, start, end, act)]
            pos += len(window)
            start = end
            continue
        commit = None if last else _commit_point(result, start, end)
        if commit is not None:
            result, next_start = result[:commit[0]], commit[1]
        else:
            next_start = end
        used = 0
        for label, first, frames, k, score in result:
            s = start + first * FRAME + FRAME_DELAY
            e = min(s + frames * FRAME, next_start + FRAME_DELAY)
            placed.append((label, s, e, -1 if k < 0 else pos + k))
            if k >= 0:
                used = max(used, k + 1)
                scores.append((score, frames))
        pos += used
        start = next_start
    if pos < len(tokens):          # the audio ran out: squeeze the rest into the end
        problems.append(f"{len(tokens) - pos} words found no speech")
        rest = tokens[pos:]
        room = 0.012 * sum(len(t.phones) for t in rest)          # at least 12 ms a phone
        tail = max(0.0, min(placed[-1][2] if placed else 0.0, duration - room))
        placed = [(ph, s, min(e, tail), k) for ph, s, e, k in placed if s < tail]
        placed += [(ph, s, e, pos + k) for ph, s, e, k in _spread(rest, tail, duration, act)]
    phones = refine_pause_edges(_timeline(placed, tokens, words, duration), audio.samples, audio.rate)
    problems += _mismatch(phones, act, scores, tokens)
    if problems:
        where = f"{text_path}: " if text_path else ""
        message = (f"{where}the transcript does not seem to match {audio.path} ({'; '.join(problems)}); "
                   "the alignment is a best guess")
        warnings.warn(message, TranscriptMismatchWarning, stacklevel=2)
    return Alignment(tuple(phones), duration, tuple(problems))


def _timeline(placed, tokens: list[_Token], words: list[Word], duration: float) -> list[Phone]:
    """Contiguous phones from 0 to ``duration``: gaps become SIL, neighbouring SILs merge."""
    out: list[Phone] = []
    t = 0.0
    for label, s, e, k in sorted(placed, key=lambda p: p[1]):
        s, e = round(max(s, t), 4), round(min(e, duration), 4)
        if e - s < 1e-3:
            continue
        if s - t >= 1e-3:
            out.append(Phone(t, s, SIL))
        else:
            s = t
        index = tokens[k].word_index if k >= 0 else -1
        out.append(Phone(s, e, label, words[index].text if index >= 0 else "", index)
                   if label != SIL else Phone(s, e, SIL))
        t = e
    if duration - t >= 1e-3:
        out.append(Phone(t, duration, SIL))
    elif out:
        last = out[-1]
        out[-1] = Phone(last.start, duration, last.phoneme, last.word, last.word_index)
    merged: list[Phone] = []
    for p in out:
        if merged and p.phoneme == SIL and merged[-1].phoneme == SIL:
            merged[-1] = Phone(merged[-1].start, p.end, SIL)
        else:
            merged.append(p)
    return merged


def _mismatch(phones: list[Phone], act: Activity, scores, tokens) -> list[str]:
    """Reasons to doubt that the transcript is what was said (empty when it fits)."""
    problems = []
    speech = act.speech
    in_sil = 0
    for p in phones:
        if p.phoneme == SIL:
            in_sil += int(speech[int(round(p.start / FRAME)):int(round(p.end / FRAME))].sum())
    if speech.sum() and in_sil / speech.sum() > 0.3:
        problems.append(f"{100 * in_sil / speech.sum():.0f} % of the speech matched no word")
    spans: dict[int, list] = {}
    for p in phones:
        if p.word_index >= 0:
            spans.setdefault(p.word_index, []).append(p.end - p.start)
    squeezed = sum(1 for d in spans.values() if sum(d) <= FRAME * (_MIN_PHONE * len(d) + 1))
    if spans and squeezed / len(spans) > 0.4:
        problems.append(f"{squeezed} of {len(spans)} words squeezed to the shortest possible length")
    frames = sum(f for _, f in scores)
    if frames and sum(s for s, _ in scores) / frames < MISMATCH_SCORE:
        problems.append("the phonemes fit the sound poorly")
    return problems


def align_files(sound: str | os.PathLike, text: str | os.PathLike) -> Alignment:
    """Read a WAV and its transcript and align them (AudioError / FDLInputError for bad files)."""
    return align(read_wav(sound), read_transcript(text), text)
