"""Benchmark of the Lip-Sync module on speech with known word timing.

Every utterance is made of words synthesised one at a time with espeak-ng (several voices and
speeds), trimmed to their audible extent (amplitude above 1/50 of the word's peak) and joined
with random known gaps (0-400 ms, some words abutting), over a white noise floor at -55 dBFS, so
every word boundary is known to the sample. Printed: the median and 90th-percentile
word-boundary error (ms); the share of p/b/m whose lips reach closure (and of f/v reaching
lip-teeth contact) in the rendered mouth at 25 and 30 fps; the real-time factor of the alignment
(WAV reading and resampling included; the one-off loading of the dictionary and acoustic model is
reported separately).

    .venv/bin/python bench/lipsync.py [--utterances 3] [--long | --long-only]

``--long`` then aligns two 10-minute recordings, each in a fresh process: about 1000 words in
sentences built like the utterances (several voices and speeds, pauses between sentences, so every
boundary is known), and 1700 words of continuous espeak-ng speech with hardly a pause (no timing
known: words placed and in order). For each it prints the real-time factor (wall clock and CPU),
the peak resident memory of the process (and what loading the model alone takes), the words
placed, the bilabial closure at 25 fps and, for the first, the word-boundary errors.
Targets: median <= 15 ms, p90 <= 30 ms, closure 100 %, real-time factor <= 0.05.
"""

from __future__ import annotations

import argparse
import json
import random
import resource
import subprocess
import sys
import tempfile
import time
import warnings
import wave
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fdl_addon.engine.lipsync import LipSyncModule, align_files  # noqa: E402
from fdl_addon.engine.lipsync.coarticulation import frame_times  # noqa: E402
from fdl_addon.engine.visemes import viseme_table  # noqa: E402

WORDS = ("bob moved five boxes of blue paper over the river before noon people make maybe from very "
         "vote view food move music phone mouth both baby puppy happy summer window water morning "
         "evening family number open simple about above between problem possible table garden yellow "
         "orange purple brown simple smooth moon soup room wolf woman warm thumb lamb jump camp "
         "stop map ship fish leaf wave love cave movie seven twelve ninety power flower pool "
         "rubber bubble umbrella mother father brother forever").split()
VOICES = ("en-us", "en-us+f3", "en-gb", "en-us+m3")
SPEEDS = (140, 175, 220)
GAPS = (0.0, 0.0, 0.04, 0.08, 0.15, 0.25, 0.4)
RATE = 22050
TRIM = 0.02                # a word is where its amplitude exceeds this share of its peak
NOISE_DBFS = -55.0         # white noise floor under the whole utterance


_WORD_CACHE: dict[tuple[str, str, int], np.ndarray] = {}


def synth(word: str, voice: str, speed: int, tmp: Path) -> np.ndarray:
    """One word from espeak-ng, trimmed to where it is audible: 1/50 of its peak amplitude (-34 dB)."""
    key = (word, voice, speed)
    if key not in _WORD_CACHE:
        _WORD_CACHE[key] = _synth(word, voice, speed, tmp)
    return _WORD_CACHE[key]


def _synth(word: str, voice: str, speed: int, tmp: Path) -> np.ndarray:
    out = tmp / "word.wav"
    subprocess.run(["espeak-ng", "-v", voice, "-s", str(speed), "-w", str(out), word], check=True)
    with wave.open(str(out)) as w:
        x = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(np.float64) / 32768.0
        assert w.getframerate() == RATE
    loud = np.flatnonzero(np.abs(x) > np.abs(x).max() * TRIM)
    return x[loud[0]:loud[-1] + 1]


def utterance(rng: random.Random, voice: str, speed: int, tmp: Path, n_words: int, noise: bool = True):
    """(samples, [(word, start, end)]) with known boundaries: 0.3 s of silence on both ends."""
    words = [rng.choice(WORDS) for _ in range(n_words)]
    pieces, truth, t = [np.zeros(int(0.3 * RATE))], [], 0.3
    for k, word in enumerate(words):
        x = synth(word, voice, speed, tmp)
        truth.append((word, t, t + len(x) / RATE))
        pieces.append(x)
        t += len(x) / RATE
        gap = 0.3 if k == n_words - 1 else rng.choice(GAPS)
        pieces.append(np.zeros(int(round(gap * RATE))))
        t += int(round(gap * RATE)) / RATE
    samples = np.concatenate(pieces)
    if noise:
        floor = 10 ** (NOISE_DBFS / 20)
        samples += np.random.default_rng(rng.randrange(1 << 30)).normal(0, floor, len(samples))
    return samples, truth


def long_recording(rng: random.Random, seconds: float, tmp: Path):
    """(samples, [(word, start, end)], transcript) of about ``seconds`` of speech: sentences of 6-12
    words built like :func:`utterance` (each with a voice and speed of its own), joined by pauses of
    0.35-1.1 s. The transcript has capitals and full stops, as a user's would."""
    pieces, truth, sentences, t = [], [], [], 0.0
    while t < seconds:
        voice, speed = rng.choice(VOICES), rng.choice(SPEEDS)
        samples, words = utterance(rng, voice, speed, tmp, rng.randint(6, 12), noise=False)
        cut = int(round((0.3 - rng.uniform(0.0, 0.25)) * RATE))       # lead-in silence 0.05-0.3 s
        samples = samples[cut:]
        truth += [(w, t + s - cut / RATE, t + e - cut / RATE) for w, s, e in words]
        sentences.append(" ".join(w for w, _, _ in words).capitalize() + ".")
        pause = int(round(rng.uniform(0.0, 0.5) * RATE))
        pieces += [samples, np.zeros(pause)]
        t += (len(samples) + pause) / RATE
    out = np.concatenate(pieces)
    out += np.random.default_rng(rng.randrange(1 << 30)).normal(0, 10 ** (NOISE_DBFS / 20), len(out))
    return out, truth, " ".join(sentences)


def write_wav(path: Path, samples: np.ndarray) -> None:
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(RATE)
        w.writeframes(np.clip(np.round(samples * 32767), -32768, 32767).astype("<i2").tobytes())


def core_frames(start: float, end: float, times: np.ndarray) -> np.ndarray:
    inside = np.flatnonzero((times >= start) & (times < end))
    return inside if len(inside) else np.array([int(np.argmin(np.abs(times - (start + end) / 2)))])


def mouth_checks(module: LipSyncModule, fps: float, fv_target: float) -> tuple[int, int, int, int]:
    """(bilabials closed, bilabials, f/v in contact, f/v) in the rendered mouth at ``fps``."""
    n = module.n_frames(fps)
    values = module.render(n, fps, 0).values
    times = frame_times(n, fps)
    gap = -(values[:, 3] + values[:, 4])                 # FAP 4 lowers the upper lip, 5 raises the lower
    closed = total = contact = fv = 0
    for p in module.alignment.phones:
        if p.phoneme in ("P", "B", "M"):
            total += 1
            closed += bool(gap[core_frames(p.start, p.end, times)].min() <= 0.0)
        elif p.phoneme in ("F", "V"):
            fv += 1
            contact += bool(values[core_frames(p.start, p.end, times), 4].max() >= 0.9 * fv_target)
    return closed, total, contact, fv


def run(args) -> None:
    rng = random.Random(args.seed)
    errors, durations, align_time = [], 0.0, 0.0
    checks = {25: np.zeros(4, int), 30: np.zeros(4, int)}
    fv_target = viseme_table()[2, 4]
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        t0 = time.perf_counter()
        warm = tmp / "warm.wav"
        write_wav(warm, utterance(rng, "en-us", 175, tmp, 3)[0])
        (tmp / "warm.txt").write_text("hello")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            align_files(warm, tmp / "warm.txt")
        print(f"one-off start-up (dictionary, acoustic model): {time.perf_counter() - t0:.2f} s")
        n_utt = 0
        for voice in VOICES:
            for speed in SPEEDS:
                for _ in range(args.utterances):
                    samples, truth = utterance(rng, voice, speed, tmp, rng.randint(6, 12))
                    wav, txt = tmp / f"u{n_utt}.wav", tmp / f"u{n_utt}.txt"
                    write_wav(wav, samples)
                    txt.write_text(" ".join(w for w, _, _ in truth))
                    module = LipSyncModule(wav, txt)
                    t = time.perf_counter()
                    alignment = module.alignment
                    align_time += time.perf_counter() - t
                    durations += len(samples) / RATE
                    found = alignment.words()
                    assert [w for _, w, _, _ in found] == [w for w, _, _ in truth], "word lost"
                    for (_, _, s, e), (_, ts, te) in zip(found, truth, strict=True):
                        errors += [abs(s - ts) * 1000, abs(e - te) * 1000]
                    for fps in checks:
                        checks[fps] += mouth_checks(module, fps, fv_target)
                    n_utt += 1
    errors = np.array(errors)
    print(f"utterances: {n_utt} ({len(VOICES)} voices x {len(SPEEDS)} speeds), {durations:.1f} s of speech, "
          f"{len(errors)} word boundaries")
    print(f"word-boundary error: median {np.median(errors):.1f} ms, p90 {np.percentile(errors, 90):.1f} ms, "
          f"mean {errors.mean():.1f} ms, max {errors.max():.0f} ms")
    for fps, (closed, total, contact, fv) in checks.items():
        print(f"{fps} fps: bilabial closure {closed}/{total} = {100 * closed / max(total, 1):.1f} %, "
              f"f/v lip-teeth contact {contact}/{fv} = {100 * contact / max(fv, 1):.1f} %")
    print(f"real-time factor (alignment incl. WAV reading): {align_time / durations:.4f}")
    if args.long:
        long_run(rng)


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, in MB (VmHWM; ``ru_maxrss`` would include
    the parent's, as Linux keeps it across ``exec``)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def align_child(wav: str, txt: str, out: str) -> None:
    """Run in a fresh process by ``--long``: align one recording, write words, timings and memory."""
    from fdl_addon.engine.lipsync.decoder import BEAMS, decoder
    from fdl_addon.engine.lipsync.pronounce import lexicon

    lexicon(), decoder(BEAMS[0])                               # the one-off start-up, not timed
    loaded = peak_rss_mb()
    module = LipSyncModule(wav, txt)
    wall, cpu = time.perf_counter(), time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        alignment = module.alignment
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    peak = peak_rss_mb()
    closed, total, _, _ = mouth_checks(module, 25, viseme_table()[2, 4])
    Path(out).write_text(json.dumps({
        "words": [(w, s, e) for _, w, s, e in alignment.words()], "duration": alignment.duration,
        "wall": wall, "cpu": cpu, "rss_loaded": loaded, "rss_peak": peak, "closed": closed,
        "bilabials": total, "warnings": [str(w.message) for w in caught]}))


def long_report(name: str, wav: Path, txt: Path, truth=None) -> None:
    """Align ``wav`` in a child process and print its figures (boundary errors if ``truth``)."""
    out = wav.with_suffix(".json")
    subprocess.run([sys.executable, __file__, "--align-child", str(wav), str(txt), str(out)], check=True)
    r = json.loads(out.read_text())
    spoken = txt.read_text().split()
    found = [w for w, _, _ in r["words"]]
    print(f"{name}: {r['duration'] / 60:.1f} min, {len(found)} of {len(spoken)} words placed, in order: "
          f"{[w.strip('.,').lower() for w in found] == [w.strip('.,').lower() for w in spoken]}; "
          f"real-time factor {r['wall'] / r['duration']:.4f} (CPU {r['cpu'] / r['duration']:.4f}, "
          f"{r['wall']:.1f} s); peak memory {r['rss_peak']:.0f} MB (after loading the model "
          f"{r['rss_loaded']:.0f} MB); bilabial closure {r['closed']}/{r['bilabials']}; "
          f"warnings: {len(r['warnings'])}")
    for message in r["warnings"]:
        print(f"    warning: {message[:300]}")
    if truth is not None:
        errors = np.array([abs(a - b) * 1000 for (_, s, e), (_, ts, te) in zip(r["words"], truth, strict=True)
                           for a, b in ((s, ts), (e, te))])
        median, p90, p99 = np.percentile(errors, [50, 90, 99])
        print(f"    word-boundary error: median {median:.1f} ms, p90 {p90:.1f} ms, p99 {p99:.0f} ms, "
              f"max {errors.max():.0f} ms over {len(errors)} boundaries")


def long_run(rng: random.Random) -> None:
    """Two 10-minute recordings, each aligned in a fresh process: sentences of words with known
    timing (as above, joined by pauses), and continuous espeak-ng speech (no word timing known,
    hardly a pause: the hard case for the silence model)."""
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        samples, truth, text = long_recording(rng, 600.0, tmp)
        write_wav(tmp / "sentences.wav", samples)
        (tmp / "sentences.txt").write_text(text)
        long_report("10-minute sentences, known timing", tmp / "sentences.wav", tmp / "sentences.txt", truth)
        text = " ".join(rng.choice(WORDS) + ("." if rng.random() < 0.12 else "") for _ in range(1700))
        (tmp / "continuous.txt").write_text(text)
        subprocess.run(["espeak-ng", "-v", "en-us", "-s", "165", "-w", str(tmp / "continuous.wav"), "-f",
                        str(tmp / "continuous.txt")], check=True)
        long_report("continuous espeak-ng speech", tmp / "continuous.wav", tmp / "continuous.txt")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--utterances", type=int, default=3, help="utterances per voice and speed")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--long", action="store_true", help="also align two 10-minute recordings")
    parser.add_argument("--long-only", action="store_true", help="only the 10-minute recordings")
    parser.add_argument("--align-child", nargs=3, metavar=("WAV", "TXT", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.align_child:
        align_child(*args.align_child)
    elif args.long_only:
        long_run(random.Random(args.seed))
    else:
        run(args)
