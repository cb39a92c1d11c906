"""Helpers for the extension tests: the build tool loaded as a module, and tiny wheels."""

from __future__ import annotations

import importlib.util
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("build_extension", REPO / "tools" / "build_extension.py")
build_extension = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build_extension)


def make_wheel(folder: Path, name: str, platform_tag: str, python_tag: str = "py3") -> Path:
    """A minimal valid wheel holding one module ``name`` (``VALUE = '<platform_tag>'``)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}-1.0-{python_tag}-none-{platform_tag}.whl"
    info = f"{name}-1.0.dist-info"
    files = {f"{name}/__init__.py": f"VALUE = {platform_tag!r}\n",
             f"{info}/METADATA": f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n",
             f"{info}/WHEEL": f"Wheel-Version: 1.0\nGenerator: test\nRoot-Is-Purelib: true\n"
                              f"Tag: {python_tag}-none-{platform_tag}\n"}
    record = "".join(f"{k},,\n" for k in files) + f"{info}/RECORD,,\n"
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in files.items():
            zf.writestr(k, v)
        zf.writestr(f"{info}/RECORD", record)
    return path
