"""Benchmark of the ``batch`` command: lines per second on 1 and on N worker processes, same run.

The lines are the real read speech of ``../shared/real-speech`` (80 sentences of 2-5 s, 8 speakers)
when it is there, else sentences synthesised with espeak-ng. Each figure is the wall clock of a
whole ``python -m fdl_addon.engine batch`` command (interpreter start, worker start, model loading
included) into a fresh folder, the best of ``--repeat`` runs made in turn with each job count.
Printed beside them: the baseline of today's way, one ``align`` process per line (on the first
``--naive`` lines), and a rerun over the finished lines, which should do nothing. The outputs of
every job count are compared byte for byte. Beside each figure: how busy the whole machine was
during that run (on an idle machine about 100/N % for 1 job; more means others shared the cores).

    .venv/bin/python bench/batch.py [--lines 80] [--jobs 2] [--naive 8] [--repeat 2] [--speech DIR]

Goal on 2 cores: 2 jobs >= 1.6x the lines per second of 1 job (the machine must be otherwise idle).
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SENTENCES = ("Bob moved five boxes of blue paper.", "Maybe people will vote before noon.",
             "A happy summer morning by the river.", "My mother lost the map in the garden.",
             "Seven purple flowers open above the pool.", "The puppy jumped over a yellow umbrella.",
             "Every evening the family plays music.", "Both brothers move the table to the window.")
VOICES = ("en-us", "en-gb", "en-us+f3", "en-us+m3")


def real_lines(folder: Path, n: int) -> list[tuple[str, Path, Path]]:
    return [(w.stem, w, w.with_suffix(".txt")) for w in sorted(folder.glob("*.wav"))[:n]]


def spoken_lines(folder: Path, n: int) -> list[tuple[str, Path, Path]]:
    lines = []
    for i in range(n):
        name, text = f"line{i:03d}", SENTENCES[i % len(SENTENCES)]
        wav, txt = folder / f"{name}.wav", folder / f"{name}.txt"
        subprocess.run(["espeak-ng", "-v", VOICES[i % len(VOICES)], "-s", str(150 + 10 * (i % 5)), "-w", str(wav),
                        text], check=True)
        txt.write_text(text, encoding="utf-8")
        lines.append((name, wav, txt))
    return lines


def busy_jiffies() -> tuple[int, int]:
    """(busy, total) CPU time of the whole machine so far, in jiffies (Linux)."""
    fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = fields[3] + fields[4]
    return sum(fields) - idle, sum(fields)


def engine(*args, busy: list | None = None) -> float:
    """Wall-clock seconds of one engine command; how busy the whole machine was goes to ``busy``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    before = busy_jiffies()
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "fdl_addon.engine", *map(str, args)], env=env, cwd=REPO,
                          capture_output=True, text=True)
    took = time.perf_counter() - started
    after = busy_jiffies()
    if proc.returncode != 0:
        sys.exit(f"{args[0]} failed: {proc.stderr.strip()}")
    if busy is not None:
        busy.append((after[0] - before[0]) / max(after[1] - before[1], 1))
    return took


def outputs(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in out.iterdir() if p.suffix in (".fap", ".tsv")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lines", type=int, default=80)
    parser.add_argument("--jobs", type=int, default=2, help="the job count compared with 1 (2)")
    parser.add_argument("--naive", type=int, default=8, help="lines for the one-process-per-line baseline")
    parser.add_argument("--repeat", type=int, default=2, help="runs per job count, the best counts (2)")
    parser.add_argument("--speech", type=Path, default=REPO.parent / "shared" / "real-speech")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.speech.is_dir():
            lines, source = real_lines(args.speech, args.lines), f"real speech from {args.speech}"
        else:
            lines, source = spoken_lines(tmp, args.lines), "espeak-ng sentences"
        manifest = tmp / "manifest.csv"
        with manifest.open("w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerows([("name", "speech", "transcript"), *lines])
        print(f"{len(lines)} lines of {source}; {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")

        naive = lines[:args.naive]
        took = sum(engine("align", wav, txt, "--phonemes", tmp / f"naive_{name}.tsv") for name, wav, txt in naive)
        print(f"  one align process per line: {len(naive) / took:6.2f} lines/s (on {len(naive)} lines)")
        times, busy, results = {1: [], args.jobs: []}, {1: [], args.jobs: []}, {}
        for attempt in range(args.repeat):          # interleaved, so that a busy spell hits both
            for jobs in times:
                out = tmp / f"out{jobs}_{attempt}"
                times[jobs].append(engine("batch", manifest, "--out", out, "--jobs", jobs, busy=busy[jobs]))
                results.setdefault(jobs, outputs(out))
        rates = {jobs: len(lines) / min(t) for jobs, t in times.items()}
        for jobs, t in times.items():
            best = t.index(min(t))
            print(f"  batch --jobs {jobs}: {rates[jobs]:6.2f} lines/s (best of {', '.join(f'{x:.1f}' for x in t)} s; "
                  f"machine {100 * busy[jobs][best]:.0f} % busy during it)")
        print(f"  speed-up of {args.jobs} jobs over 1: {rates[args.jobs] / rates[1]:.2f}x; "
              f"outputs identical: {results[1] == results[args.jobs]}")
        took = engine("batch", manifest, "--out", tmp / "out1_0", "--jobs", 1)
        print(f"  rerun over the finished lines: {took:.2f} s for {len(lines)} lines (nothing to do)")


if __name__ == "__main__":
    main()
