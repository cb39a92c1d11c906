"""Fuzz run: many seeded cases of every input the engine reads (Lua scripts, FDL fields, ``.fap``
files, WAV headers, video files), in-process, with the generators of ``tests/fuzzcases.py``.

Prints, per target, how many cases were tried, refused cleanly (one line, FDLInputError), accepted,
and failed (any other exception, several lines, an invalid result, or more than 5 s), the slowest
case, and the first failures. Exit code 1 when anything failed.

    .venv/bin/python bench/fuzz.py [--cases 200] [--seed 1] [--target lua ...]
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from fuzzcases import TARGETS, runner  # noqa: E402

#: Video cases decode and track a clip each: fewer of them.
SHARE = {"video": 0.15}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=200, help="cases per target (default 200)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--target", action="append", choices=TARGETS)
    args = parser.parse_args()
    interop = Path(os.environ.get("FDL_SHARED", REPO.parent / "shared")) / "interop"
    failed = 0
    print(f"{'target':<8}{'tried':>7}{'clean':>7}{'accepted':>10}{'failures':>10}{'slowest':>10}{'total':>9}")
    for target in args.target or TARGETS:
        with tempfile.TemporaryDirectory() as tmp:
            run = runner(target, Path(tmp), interop)
            rng = random.Random(f"{args.seed}-{target}")
            n = max(1, int(args.cases * SHARE.get(target, 1.0)))
            started = time.monotonic()
            outcomes = [run(rng) for _ in range(n)]
            total = time.monotonic() - started
        counts = Counter(o.status for o in outcomes)
        slowest = max(o.seconds for o in outcomes)
        print(f"{target:<8}{n:>7}{counts['clean']:>7}{counts['accepted']:>10}{counts['failure']:>10}"
              f"{slowest:>9.2f}s{total:>8.1f}s")
        for o in [o for o in outcomes if o.status == "failure"][:5]:
            print(f"    failure: {o.detail}")
        failed += counts["failure"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
