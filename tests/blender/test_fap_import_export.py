"""Every ``.fap`` file written by other players plays on a bundled rig, and a rig's bake exports
back to ``.fap`` with the same values within one FAP unit."""

import numpy as np
import pytest
from rigtools import INTEROP, open_rig, stream_of

from fdl_addon.blender import bake, fapio
from fdl_addon.engine.fapfile import read_fap

FILES = sorted(INTEROP.glob("*.fap"))
assert FILES, f"no .fap files in {INTEROP}"


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_interop_file_imports_and_round_trips(path, tmp_path):
    mesh, armature = open_rig("round")
    original = read_fap(path)
    report = fapio.import_fap(path, mesh, armature)
    assert report.frame_end - report.frame_start + 1 == original.n_frames
    out = tmp_path / "back.fap"
    fapio.export_fap(mesh, out, armature)
    back = read_fap(out)
    assert back.n_frames == original.n_frames and back.fps == pytest.approx(original.fps)
    for number in report.baked:
        if not original.mask[:, number - 1].any():      # a lip contour filled in from its partner
            continue
        values = original.column(number)
        inside = np.ones(len(values), bool)
        if number in report.clamped:                      # compare the frames the rig could play
            _, lo, hi = report.clamped[number]
            inside = (values >= lo - 0.5) & (values <= hi + 0.5)
        diff = np.abs(back.column(number) - values)[inside]
        assert diff.size == 0 or diff.max() <= 1.0, f"FAP {number} differs by {diff.max()}"
    assert set(report.baked) <= set(np.flatnonzero(back.mask.any(axis=0)) + 1)


def test_round_trip_of_every_mapped_fap_on_the_long_head(tmp_path):
    mesh, armature = open_rig("long")
    from fdl_addon.blender import rigmap

    mapped = sorted(rigmap.load_map(mesh).targets)
    rng = np.random.default_rng(7)
    draws = rng.integers(-200, 200, (8, len(mapped))).astype(float)
    frames = [dict(zip(mapped, row, strict=True)) for row in draws]
    for frame in frames:                    # unidirectional FAPs only go one way
        for n in (3, 14, 41, 42):
            frame[n] = abs(frame[n])
    stream = stream_of(frames)
    report = bake.bake(stream, mesh, armature)
    assert report.clamped == {} and report.unmapped == []
    back = fapio.export_fap(mesh, tmp_path / "long.fap", armature)
    written = read_fap(tmp_path / "long.fap")
    assert np.abs(back.values - stream.values)[:, np.array(mapped) - 1].max() < 0.05
    assert np.abs(written.values - stream.values).max() <= 1.0
