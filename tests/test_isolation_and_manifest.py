"""The engine and the retargeting core import without Blender, and the extension manifest passes
Blender's validator."""

import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fdltest import REPO

import fdl_addon.engine
import fdl_addon.retarget

PACKAGES = {"engine": (fdl_addon.engine, "fdl_addon.engine.sync", 10),
            "retarget": (fdl_addon.retarget, "fdl_addon.retarget.plan", 4)}


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_bpy_free_packages_and_all_their_modules_import_with_bpy_blocked(package):
    root, sample, least = PACKAGES[package]
    modules = sorted(m.name for m in pkgutil.walk_packages(root.__path__, root.__name__ + ".")
                     if not m.name.endswith("__main__"))
    assert sample in modules and len(modules) > least
    code = ("import sys\nfor name in ('bpy', 'mathutils', 'bpy_extras'): sys.modules[name] = None\n"
            "import importlib\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            "assert 'bpy' not in [k for k, v in sys.modules.items() if v is not None]\nprint('ok')")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_no_bpy_free_source_imports_blender_modules_even_lazily(package):
    pattern = re.compile(r"^\s*(import|from)\s+(bpy|mathutils|bpy_extras)\b", re.MULTILINE)
    for path in (REPO / "fdl_addon" / package).rglob("*.py"):
        assert not pattern.search(path.read_text()), f"{path} imports a Blender module"


def _validator() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("bpy")
    root = Path(spec.origin).parent
    found = sorted(root.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    assert found, "blender_ext.py not found inside the bpy wheel"
    return found[0]


def test_manifest_passes_blenders_validator(tmp_path):
    stage = tmp_path / "fdl_addon"
    shutil.copytree(REPO / "fdl_addon", stage, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "blender_manifest.toml", stage / "blender_manifest.toml")
    result = subprocess.run([sys.executable, str(_validator()), "validate", str(stage)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    text = (REPO / "blender_manifest.toml").read_text()
    assert 'blender_version_min = "4.5.0"' in text and 'id = "fdl_addon"' in text


def test_validator_rejects_a_broken_manifest(tmp_path):
    stage = tmp_path / "broken"
    stage.mkdir()
    (stage / "__init__.py").write_text("")
    manifest = (REPO / "blender_manifest.toml").read_text().replace('id = "fdl_addon"', 'id = "fdl addon!"')
    (stage / "blender_manifest.toml").write_text(manifest)
    result = subprocess.run([sys.executable, str(_validator()), "validate", str(stage)],
                            capture_output=True, text=True)
    assert result.returncode != 0
