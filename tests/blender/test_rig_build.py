"""The committed heads are what ``rigs/build_rigs.py`` builds: same feature points, same FAP shape
keys (names, shapes and calibration), same bones."""

import importlib
import sys

import numpy as np
import pytest
from rigtools import RIGS, open_rig

from fdl_addon.blender import calibrate, rigmap


def describe(mesh, armature) -> dict:
    groups = rigmap.feature_point_groups(mesh)
    keys = mesh.data.shape_keys.key_blocks
    return {
        "points": rigmap.feature_points(mesh, groups),
        "keys": {kb.name: calibrate.key_coords(kb) for kb in keys},
        "map": rigmap.load_map(mesh).to_dict(),
        "bones": {b.name: np.array(b.head_local) for b in armature.data.bones},
        "vertices": len(mesh.data.vertices),
    }


@pytest.fixture(scope="module")
def build_rigs():
    sys.path.insert(0, str(RIGS))
    try:
        yield importlib.import_module("build_rigs")
    finally:
        sys.path.remove(str(RIGS))


def test_build_script_reproduces_the_committed_long_head(build_rigs):
    mesh = build_rigs.build("long")
    built = describe(mesh, rigmap.find_rig(mesh)[1])
    committed = describe(*open_rig("long"))
    assert built["vertices"] == committed["vertices"]
    assert built["points"].keys() == committed["points"].keys()
    for name, point in built["points"].items():
        assert np.allclose(point, committed["points"][name], atol=1e-4), name
    assert built["keys"].keys() == committed["keys"].keys()
    for name, co in built["keys"].items():
        assert np.abs(co - committed["keys"][name]).max() < 1e-4, name
    assert built["map"].keys() == committed["map"].keys()
    assert built["map"]["faps"].keys() == committed["map"]["faps"].keys()
    for k, v in built["map"]["fapu"].items():
        assert v == pytest.approx(committed["map"]["fapu"][k], rel=1e-4)
    assert built["bones"].keys() == committed["bones"].keys() == {"neck", "head", "jaw", "eye.L", "eye.R"}
