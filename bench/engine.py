"""Benchmark: a 10-minute FDL scene (15,000 frames at 25 fps) through the whole engine.

The scene has an expression storyboard, a viseme script and idle head noise, all computed by Lua
in the FDL itself. Prints frames per second of loading + rendering, of writing the ``.fap`` file,
and the speed-up of the vectorised synchronisation over a naive per-frame, per-FAP Python loop
measured on a slice in the same run.

    .venv/bin/python bench/engine.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fdl_addon.engine.fapfile import format_fap  # noqa: E402
from fdl_addon.engine.faps import EYELIDS, HEAD, MOUTH  # noqa: E402
from fdl_addon.engine.fdl import load_scene  # noqa: E402
from fdl_addon.engine.noise import head_motion  # noqa: E402
from fdl_addon.engine.scene import render_scene  # noqa: E402
from fdl_addon.engine.seeds import IDLE, module_seed  # noqa: E402
from fdl_addon.engine.sync import CLOSED_LIDS, EYES_SHARE, VISEME_SHARE, synchronise  # noqa: E402

FRAMES = 15_000

SCENE = """
FDL = {visemeScript = "sentence.fdl", expressionScript = "expressions.sb", output = "bench",
       blending = "%s"}
"""
EXPRESSIONS = """
local names = {"joy", "sadness", "surprise", "anger", "disgust", "fear", "trust", "tongueout",
               "inlove", "worry", "sleepy"}
expressions = {}
for i = 1, %d do expressions[i] = {names[(i - 1) %% #names + 1], 100, 0.5 + (i %% 5) / 10} end
"""
SENTENCE = """
local visemes = {"silence", "pbm", "fv", "th", "td", "kg", "ch", "sz", "nl", "r", "a", "e", "i", "o", "u"}
Sentence = {}
local total, i = 0, 0
while total < %d do
  i = i + 1
  local d = 2 + (i * 7) %% 6
  Sentence[i] = {visemes[(i * 11) %% #visemes + 1], d}
  total = total + d
end
Sentence[i][2] = Sentence[i][2] - (total - %d)
if Sentence[i][2] < 1 then Sentence[i][2] = 1 end
"""


def naive_synchronise(n, fps, e, v, y, seed):
    """The paper's rules written the obvious way: a Python loop per frame and per FAP."""
    speaking = [max(v.weight[f, m - 1] for m in MOUTH) for f in range(n)]
    noise = head_motion(n, fps, module_seed(seed, IDLE), activity=np.array(speaking))
    out = np.zeros((n, 68))
    for f in range(n):
        for k in range(68):
            number = k + 1
            ew, vw, yw = e.weight[f, k], v.weight[f, k], y.weight[f, k]
            value = e.values[f, k] + v.values[f, k] + y.values[f, k]
            if number in MOUTH:
                share = 1 - (1 - VISEME_SHARE) * ew
                value = e.values[f, k] * (1 - share * vw) + v.values[f, k] * share * vw + y.values[f, k]
            elif number in EYELIDS:
                share = 1 - (1 - EYES_SHARE) * ew
                value = e.values[f, k] * (1 - share * yw) + y.values[f, k] * share * yw + v.values[f, k]
            if number in EYELIDS and y.blink is not None:
                value += y.blink[f] * (CLOSED_LIDS[number] - value)
            for t in (e, v, y):                       # hard constraints (lip closures)
                if t.override is not None:
                    value += t.override[f, k] * (t.values[f, k] - value)
            if number in HEAD:
                value = (e.values[f, k] + noise[number][f]) * (1 - yw) + y.values[f, k] * yw
            out[f, k] = value
    return out


def main():
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "expressions.sb").write_text(EXPRESSIONS % (FRAMES // 100))
        (tmp / "sentence.fdl").write_text(SENTENCE % (FRAMES, FRAMES))
        for blending in ("linear", "coarticulation"):
            (tmp / "bench.fdl").write_text(SCENE % blending)
            try:
                t0 = time.perf_counter()
                scene = load_scene(tmp / "bench.fdl")
                t1 = time.perf_counter()
                stream = render_scene(scene)
                t2 = time.perf_counter()
            except ImportError as exc:
                print(f"{blending:>15}: skipped ({exc})")
                continue
            assert stream.n_frames == FRAMES, stream.n_frames
            total = t2 - t0
            print(f"{blending:>15}: {FRAMES} frames: load {t1 - t0:.3f} s, render {t2 - t1:.3f} s "
                  f"-> {FRAMES / total:,.0f} frames/s ({total / (FRAMES / 25) * 100:.3f} % of real time)")
        t0 = time.perf_counter()
        text = format_fap(stream)
        t1 = time.perf_counter()
        print(f"{'write .fap':>15}: {len(text) / 1e6:.1f} MB in {t1 - t0:.3f} s -> {FRAMES / (t1 - t0):,.0f} frames/s")

        # vectorised vs naive synchronisation on the same Tracks
        from fdl_addon.engine.expressions import ExpressionDatabase, ExpressionModule
        from fdl_addon.engine.track import Track
        from fdl_addon.engine.visemes import VisemeModule

        e = ExpressionModule(scene.expressions, ExpressionDatabase.load()).render(FRAMES, 25.0)
        v = VisemeModule(scene.visemes).render(FRAMES, 25.0)
        y = Track.empty(FRAMES)
        t0 = time.perf_counter()
        fast = synchronise(FRAMES, 25.0, expression=e, mouth=v, eyes=y)
        t_fast = time.perf_counter() - t0
        n_slice = 1_500
        t0 = time.perf_counter()
        slow = naive_synchronise(n_slice, 25.0, e.fitted(n_slice), v.fitted(n_slice), y.fitted(n_slice), 0)
        t_slow = (time.perf_counter() - t0) * FRAMES / n_slice
        used = fast.mask[0]
        assert np.allclose(slow[:, used], fast.values[:n_slice, used]), "naive and vectorised disagree"
        print(f"{'synchronise':>15}: vectorised {t_fast * 1000:.1f} ms, naive loop {t_slow:.2f} s "
              f"(extrapolated from {n_slice} frames) -> {t_slow / t_fast:,.0f}x faster")


if __name__ == "__main__":
    main()
