"""Phone passes of blocks whose words are known, in a second process or in this one.

A long recording's blocks are word-aligned one after another (:mod:`.longform`), but the phone
pass of a block that ends in a pause needs nothing from the blocks after it. So it becomes a *job*:
the block's audio, the exact word sequence its word pass found (silences and each word's
pronunciation variant included), the pronunciations of those words and the cepstral mean the word
pass left. :func:`run_job` decodes that sequence as the only path of a grammar, which puts the
decoder where the word pass left it, and runs the phone pass (:func:`align_states`). It starts
the features afresh and sets the cepstral mean first, so the phones depend on the job alone and a
job gives the same phones in either process.

:mod:`.phone_jobs` starts this file as a child process (``python -S phone_worker.py``) and talks to
it over its standard input and output: first the decoder settings, then one job after another, each
a length-prefixed pickle, each answered by one ``(job number, rows or None)``. The file imports only
the standard library and PocketSphinx, so it runs the same wherever the package is installed
(inside Blender its name is not ``fdl_addon``).
"""

from __future__ import annotations

import pickle
import struct
import sys

HEADER = struct.Struct("<Q")          # the byte length of each pickled message
EXACT = "exact"                       # the search name of a job's one-path grammar


def align_states(dec, pcm: bytes):
    """The phone pass after a word pass on ``dec``: [(word, [(phone, start frame, frames, score)])],
    or None when no path through the states stays within the beam."""
    try:
        dec.set_alignment()
        dec.start_utt()
        dec.process_raw(pcm, full_utt=True)
        dec.end_utt()
    except RuntimeError:
        return None
    return [(word.name, [(p.name, p.start, p.duration, p.score) for p in word]) for word in dec.get_alignment()]


#: The decoders made so far in this process, by their settings.
_DECODERS: dict[tuple, object] = {}


def _decoder(settings: dict):
    key = tuple(sorted(settings.items()))
    if key not in _DECODERS:
        from pocketsphinx import Decoder
        _DECODERS[key] = Decoder(**settings)
    return _DECODERS[key]


def run_job(settings: list[dict], job) -> list | None:
    """The phone rows of one job ``(words, pronunciations, pcm, cepstral mean)``, or None: with a
    decoder of each of ``settings`` in turn (the narrow beam first) until one finds a path."""
    words, pronunciations, pcm, cmn = job
    for dec in map(_decoder, settings):
        for name, phones in pronunciations:
            if dec.lookup_word(name) is None:
                dec.add_word(name, phones, True)
        dec.add_fsg(EXACT, dec.create_fsg(EXACT, 0, len(words), [(k, k + 1, 1.0, w) for k, w in enumerate(words)]))
        dec.activate_search(EXACT)
        dec.reinit_feat()                # no noise estimate carried over from the jobs before
        dec.set_cmn(cmn)
        dec.start_utt()
        dec.process_raw(pcm, full_utt=True)
        dec.end_utt()
        if dec.hyp() is None:
            continue
        dec.set_cmn(cmn)
        rows = align_states(dec, pcm)
        if rows is not None:
            return rows
    return None


def _read(stream):
    header = stream.read(HEADER.size)
    if len(header) < HEADER.size:
        return None
    return pickle.loads(stream.read(HEADER.unpack(header)[0]))


def _serve() -> None:
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    settings = _read(stdin)
    while (request := _read(stdin)) is not None:
        number, job = request
        try:
            rows = run_job(settings, job)
        except RuntimeError:             # PocketSphinx refused the grammar: the engine decides
            rows = None
        body = pickle.dumps((number, rows), protocol=pickle.HIGHEST_PROTOCOL)
        stdout.write(HEADER.pack(len(body)) + body)
        stdout.flush()


if __name__ == "__main__":
    _serve()
