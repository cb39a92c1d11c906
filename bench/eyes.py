"""Benchmark: frames per second of the Eye Behaviour module on a 10-minute eye storyboard.

15,000 frames at 25 fps cycling through every behaviour of the paper's eye script (lookTo in all
eight directions with and without the head, default talking/listening, concentration, discomfort,
distress, ironic, pursuit). Target: at least 50,000 frames/s.

    .venv/bin/python bench/eyes.py [--repeat N]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

FPS = 25
FRAMES = 15_000


def storyboard(directions) -> list:
    """A cycle of every behaviour, repeated until it lasts FRAMES frames."""
    cycle = [["lookTo", d, 8.0 + 2 * i, "yes" if i % 2 else "no", 50] for i, d in enumerate(directions[:8])]
    cycle += [["default", "talking", 0.9, 500], ["default", "listening", 0.75, 400],
              ["concentration", 0.01, 250], ["discomfort", 0.99, 0.6, 500], ["distress", 0.5, 400],
              ["ironic", 0.5, 50]]
    cycle += [["pursuit", d, 12.0, "yes", 50] for d in ("right", "upright", "up", "left")]
    raw, total = [], 0
    while total < FRAMES:
        for item in cycle:
            frames = min(item[-1], FRAMES - total)
            if frames <= 0:
                break
            raw.append(item[:-1] + [frames])
            total += frames
    return raw


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
    from fdl_addon.engine.eyes import EyeModule
    from fdl_addon.engine.storyboard import DIRECTIONS, parse_eyes

    module = EyeModule(parse_eyes(storyboard(DIRECTIONS), "bench"), talking=True)
    n = module.n_frames(FPS)
    best = float("inf")
    for seed in range(args.repeat):
        start = time.perf_counter()
        track = module.render(n, FPS, seed)
        best = min(best, time.perf_counter() - start)
    print(f"eyes: {n} frames ({n / FPS / 60:.0f} min at {FPS} fps, {len(module.entries)} entries), "
          f"best of {args.repeat}: {best * 1000:.1f} ms = {n / best:,.0f} frames/s (target >= 50,000)")
    blinks = int(((track.blink[1:] >= 0.5) & (track.blink[:-1] < 0.5)).sum())
    print(f"  {blinks} blinks ({blinks / (n / FPS / 60):.1f}/min); head driven on "
          f"{(track.weight[:, 48] > 0).mean():.0%} of frames")


if __name__ == "__main__":
    main()
