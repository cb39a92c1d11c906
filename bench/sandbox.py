"""Benchmark: what running FDL scripts in the Lua worker process costs a typical scene load.

Loads the bundled ``sample_scenes/visemes.fdl`` (a main file, an expression storyboard, an eye
storyboard and a viseme script: four scripts) and prints, beside the baseline of the same scripts
run in a Lua state inside the engine's own process (the old design, measured in the same run):

- the first load, which starts the worker process;
- a warm load (the worker is reused: one round trip per script);
- a worker restart after a script was killed at the wall-clock limit.

    .venv/bin/python bench/sandbox.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import lupa.lua54 as lupa  # noqa: E402

from fdl_addon.engine import luaworker, sandbox  # noqa: E402
from fdl_addon.engine.errors import FDLScriptError  # noqa: E402
from fdl_addon.engine.fdl import load_scene  # noqa: E402

SCENE = REPO / "sample_scenes" / "visemes.fdl"
SCRIPTS = [SCENE, *(SCENE.parent / n for n in ("expressions.sb", "eyes.sb", "sentence.fdl"))]
REPEAT = 20


def _in_process(source: bytes, limits: dict, seconds: float):
    """The old design: the same Lua state and conversion, inside the engine's own process."""
    return luaworker.run_script(lupa, source, sandbox.CHUNKNAME, limits)


def _best(fn, repeat: int = REPEAT) -> float:
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main() -> None:
    worker_execute = sandbox._execute
    sandbox._execute = _in_process
    load_scene(SCENE)
    baseline = _best(lambda: load_scene(SCENE))
    sandbox._execute = worker_execute
    started = time.perf_counter()
    load_scene(SCENE)
    cold = time.perf_counter() - started
    warm = _best(lambda: load_scene(SCENE))
    try:
        sandbox.Sandbox().run('local s = string.rep("", 2^62)', "stuck.fdl")
    except FDLScriptError:
        pass
    started = time.perf_counter()
    load_scene(SCENE)
    restart = time.perf_counter() - started
    scripts = len(SCRIPTS)
    print(f"scene load ({scripts} scripts), median of {REPEAT}:")
    print(f"  baseline: Lua inside the engine's process        {1000 * baseline:7.1f} ms")
    print(f"  worker process, warm                             {1000 * warm:7.1f} ms  "
          f"({1000 * (warm - baseline) / scripts:+.2f} ms a script)")
    print(f"  worker process, first load (starts the worker)   {1000 * cold:7.1f} ms")
    print(f"  after a script was killed (restarts the worker)  {1000 * restart:7.1f} ms")


if __name__ == "__main__":
    main()
