"""Benchmark of live speech (a microphone driving the mouth) on real recordings, beside the offline aligner.

Reads ``../shared/real-speech/`` (TIMIT-format utterances with hand-made phone labels) and feeds each
recording through the live path (:func:`fdl_addon.engine.interactive.listen.live_speech`: blocks of
10 ms on a queue, a worker thread, the streaming engine), the code path a microphone takes. Prints:

- class agreement: the share of 10 ms steps whose live mouth class (closed, narrow, open, rounded;
  :data:`~fdl_addon.engine.interactive.mouth_shapes.CLASS_OF_VISEME`) is the one of the offline
  ``align`` of the same recording with its transcript; beside it, both against the hand labels, and
  the majority class's share (what always showing one shape scores). Over every utterance, fed as
  fast as read (the classes do not depend on the pace), per speaker group (``dev``: regions 1-2, on
  which the thresholds were chosen; ``held-out``: regions 3-4) and over all;
- stillness: labelled pauses (``h#``, ``pau``, ``epi``) longer than 0.3 s in which the mouth FAPs
  move by more than 1 unit from one frame to the next, inside the pause less its first 0.15 s
  (the mouth closing after speech) and last 0.05 s (the look-ahead of the next sound);
- delay, at real-time pace (every ``--every``-th utterance): for each labelled stop closure (``pcl bcl
  tcl dcl kcl gcl``, >= 30 ms, after speech), the time from the closure's onset in the audio (the
  moment its sample was spoken: the stream's start + its time) to the moment the consumer's tick had
  the first frame whose lips are shut (FAP 4 + FAP 5 >= 0), searched from half a frame before the
  onset to a frame after the closure's end: median and p95, and the closures with no shut frame
  (missed);
- CPU: process CPU seconds per wall second of the paced runs (listener, engine at 25 frames/s and
  the consumer's 4 ms polling), beside the streaming engine alone rendering idle eyes at 25
  frames/s with the same polling over the same time; and what resampling a 48 kHz or 44.1 kHz
  microphone's 10 ms blocks costs, beside the same filter over the whole recording at once.

    .venv/bin/python bench/live_speech.py [--limit N] [--every K] [--set DIR]

Goals (issue 27): delay p95 <= 150 ms, class agreement >= 0.75 against the offline alignment, no
mouth motion in pauses over 0.3 s, <= 0.3 of one core at 25 frames/s.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from fdl_addon.engine.faps import MOUTH, columns  # noqa: E402
from fdl_addon.engine.interactive import mouth_shapes as ms  # noqa: E402
from fdl_addon.engine.interactive.listen import live_speech  # noqa: E402
from fdl_addon.engine.interactive.streaming import StreamingEngine  # noqa: E402
from fdl_addon.engine.lipsync.align import Aligner  # noqa: E402
from fdl_addon.engine.lipsync.audio import StreamResampler, audio_of, read_audio  # noqa: E402
from fdl_addon.engine.lipsync.phonemes import viseme_segments  # noqa: E402
from fdl_addon.engine.lipsync.timeline import SIL, Phone  # noqa: E402

RATE, FPS = 16000, 25.0
DEV = ("dr1", "dr2")
PAUSES = ("h#", "pau", "epi")
CLOSURES = ("pcl", "bcl", "tcl", "dcl", "kcl", "gcl")
#: TIMIT phones -> ARPAbet (closures take their stop; the rest is TIMIT's own spelling upper-cased).
_ARPABET = {"h#": SIL, "pau": SIL, "epi": SIL, "q": SIL, "pcl": "P", "bcl": "B", "tcl": "T", "dcl": "D",
            "kcl": "K", "gcl": "G", "ix": "IH", "ax": "AH", "ax-h": "AH", "axr": "ER", "ux": "UW", "em": "M",
            "en": "N", "eng": "NG", "el": "L", "nx": "N", "dx": "D", "hv": "HH"}


def label_phones(phn: Path) -> list[tuple[float, float, str]]:
    rows = [line.split() for line in phn.read_text().splitlines() if line.strip()]
    return [(int(a) / RATE, int(b) / RATE, p) for a, b, p in rows]


def classes_of(phones: list[Phone], n: int) -> np.ndarray:
    """The mouth class at every 10 ms step of a phone timeline."""
    out = np.full(n, ms.CLOSED)
    t = np.arange(n) * ms.HOP
    for s in viseme_segments(phones):
        out[(t >= s.start) & (t < s.end)] = ms.CLASS_OF_VISEME[s.viseme]
    return out


def label_timeline(labels) -> list[Phone]:
    return [Phone(a, b, _ARPABET.get(p, p.upper())) for a, b, p in labels]


def live_classes(values: np.ndarray, n: int) -> np.ndarray:
    """The class each 10 ms step shows in the live stream, by the nearest frame's mouth."""
    from fdl_addon.engine.visemes import viseme_table

    table = viseme_table()
    shapes = {ms.CLOSED: table[1], ms.OPEN: table[10], ms.ROUNDED: table[14],
              ms.NARROW: 0.5 * (table[7] + table[12])}
    lips = [2, 3, 4, 5, 6]                       # FAPs 3-7: jaw, lip opening, corners (spread / round)
    frame = np.minimum(np.round(np.arange(n) * ms.HOP * FPS).astype(int), len(values) - 1)
    rows = values[frame][:, lips]
    rest = np.abs(rows).max(axis=1) < 1.0
    cls = np.array(list(shapes))
    dist = np.stack([np.abs(rows - shapes[c][lips]).sum(axis=1) / (np.abs(shapes[c][lips]).sum() + 1)
                     for c in cls], axis=1)
    out = cls[dist.argmin(axis=1)]
    out[rest] = ms.CLOSED
    return out


def moving_pauses(labels, values: np.ndarray) -> tuple[int, int]:
    """(pauses over 0.3 s whose mouth moves, such pauses)."""
    mouth = values[:, columns(MOUTH)]
    moved = total = 0
    for a, b, p in labels:
        if p not in PAUSES or b - a <= 0.3:
            continue
        total += 1
        k0, k1 = int(np.ceil((a + 0.15) * FPS)), int(np.floor((b - 0.05) * FPS))
        inside = mouth[k0:min(k1 + 1, len(mouth))]
        moved += bool(len(inside) > 1 and np.abs(np.diff(inside, axis=0)).max() > 1.0)
    return moved, total


def closure_delays(labels, values: np.ndarray, shown_at: list[float], started: float):
    delays, missed = [], 0
    shut = (values[:, 3] + values[:, 4]) >= 0.0          # FAP 4 lowers the upper lip, FAP 5 raises the lower
    for i, (a, b, p) in enumerate(labels):
        if p not in CLOSURES or b - a < 0.03 or i == 0 or labels[i - 1][2] in PAUSES:
            continue
        k0 = max(0, int(np.ceil((a - 0.5 / FPS) * FPS)))
        k1 = min(len(shut), len(shown_at), int(np.floor((b + 1.0 / FPS) * FPS)) + 1)
        hits = np.flatnonzero(shut[k0:k1])
        if not len(hits):
            missed += 1
            continue
        delays.append(shown_at[k0 + hits[0]] - (started + a))
    return delays, missed


def engine_alone_cpu(seconds: float) -> float:
    engine = StreamingEngine(FPS, 0, talking=True, record=True)
    t0, c0 = time.perf_counter(), time.process_time()
    while (now := time.perf_counter() - t0) < seconds:
        engine.render_until(now)
        time.sleep(0.004)
    return (time.process_time() - c0) / (time.perf_counter() - t0)


def resampling_cpu(wav: Path) -> str:
    """CPU per second of audio of resampling a microphone's 10 ms blocks, beside the whole file."""
    parts = []
    for rate in (48000, 44100):
        x = read_audio(wav, rate=rate).samples
        stream, block = StreamResampler(rate), rate // 100
        c0 = time.process_time()
        for at in range(0, len(x), block):
            stream.push(x[at:at + block])
        c1 = time.process_time()
        audio_of(x, rate)
        c2 = time.process_time()
        seconds = len(x) / rate
        parts.append(f"{rate / 1000:g} kHz {(c1 - c0) / seconds:.4f} of a core (whole file {(c2 - c1) / seconds:.4f})")
    return "; ".join(parts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default=str(REPO.parent / "shared" / "real-speech"))
    ap.add_argument("--limit", type=int, default=None, help="the first N utterances only")
    ap.add_argument("--every", type=int, default=5, help="every K-th utterance at real-time pace (default 5)")
    args = ap.parse_args()
    wavs = sorted(Path(args.set).glob("*.wav"))[:args.limit]
    aligner = Aligner()
    warnings.simplefilter("ignore")
    # steps, live = offline, live = labels, offline = labels
    tally = {g: np.zeros(4) for g in ("dev", "held-out", "all")}
    counts = {g: np.zeros(4) for g in tally}
    moved = pauses = 0
    for wav in wavs:
        labels = label_phones(wav.with_suffix(".phn"))
        offline = aligner.align(read_audio(wav), wav.with_suffix(".txt"))
        stream, _ = live_speech(wav, FPS, pace=False)
        n = int(len(read_audio(wav).samples) / RATE / ms.HOP)
        ref, lab = classes_of(list(offline.phones), n), classes_of(label_timeline(labels), n)
        got = live_classes(stream.values, n)
        for g in ("dev" if wav.name.startswith(DEV) else "held-out", "all"):
            tally[g] += (n, (got == ref).sum(), (got == lab).sum(), (ref == lab).sum())
            counts[g] += np.bincount(ref, minlength=4)
        m, p = moving_pauses(labels, stream.values)
        moved, pauses = moved + m, pauses + p
    print(f"{len(wavs)} utterances, {tally['all'][0] * ms.HOP:.0f} s of speech")
    print("class agreement (10 ms steps)   live~offline  live~labels  offline~labels  majority class")
    for g, t in tally.items():
        if t[0]:
            print(f"  {g:<9} {int(t[0]):6d} steps        {t[1] / t[0]:.3f}        {t[2] / t[0]:.3f}        "
                  f"{t[3] / t[0]:.3f}          {counts[g].max() / t[0]:.3f}")
    print(f"pauses > 0.3 s with mouth motion: {moved} of {pauses}")

    paced = wavs[::max(1, args.every)]
    delays, missed, wall, cpu = [], 0, 0.0, 0.0
    for wav in paced:
        labels = label_phones(wav.with_suffix(".phn"))
        t0, c0 = time.perf_counter(), time.process_time()
        stream, session = live_speech(wav, FPS, pace=True)
        wall, cpu = wall + time.perf_counter() - t0, cpu + time.process_time() - c0
        d, m = closure_delays(labels, stream.values, session.shown_at, session.listener.started_at)
        delays += d
        missed += m
    d = np.array(delays) * 1000
    print(f"real-time pace, {len(paced)} utterances ({wall:.1f} s): closure onset -> mouth shut shown, "
          f"median {np.median(d):.0f} ms, p95 {np.percentile(d, 95):.0f} ms, max {d.max():.0f} ms "
          f"over {len(d)} closures ({missed} missed)")
    alone = engine_alone_cpu(min(wall, 20.0))
    print(f"CPU: live path {cpu / wall:.3f} of a core at {FPS:g} frames/s; streaming engine alone "
          f"(idle eyes, same polling) {alone:.3f}")
    print(f"CPU: a microphone's blocks resampled to 16 kHz: {resampling_cpu(wavs[0])}")


if __name__ == "__main__":
    main()
