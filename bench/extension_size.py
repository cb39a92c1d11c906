"""Benchmark: the size of the extension zip per platform, and what takes the room.

Builds every platform's zip (``tools/build_extension.py``; wheels are cached in ``out/extension``)
and prints, per zip, its size and the compressed size of the add-on's code, the bundled assets
(heads, sample scene) and each bundled wheel, beside the same zip as one Python's wheels alone would
make it (the previous, 3.11-only layout), so the cost of serving both Blender 4.5 and 5.3 shows.

    .venv/bin/python bench/extension_size.py
"""

from __future__ import annotations

import importlib.util
import sys
import zipfile
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("build_extension", REPO / "tools" / "build_extension.py")
build_extension = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build_extension)


def breakdown(archive: Path) -> dict[str, int]:
    """Compressed bytes per part of the zip: code, assets, and each wheel by file name."""
    parts: dict[str, int] = defaultdict(int)
    with zipfile.ZipFile(archive) as zf:
        for info in zf.infolist():
            if info.filename.startswith("wheels/"):
                parts[info.filename.split("/", 1)[1]] += info.compress_size
            elif info.filename.startswith("assets/"):
                parts["assets (heads, sample scene)"] += info.compress_size
            else:
                parts["code"] += info.compress_size
    return parts


def main() -> int:
    dist = REPO / "out" / "bench-dist"
    code = build_extension.main(["--out", str(REPO / "out" / "extension"), "--dist", str(dist)])
    if code:
        return code
    print(f"\n{'zip':<34} {'size':>9} {'3.11 only':>10}")
    for archive in sorted(dist.glob("*.zip")):
        parts = breakdown(archive)
        cp313 = sum(size for name, size in parts.items() if "-cp313-" in name)
        total = archive.stat().st_size
        print(f"{archive.name:<34} {total / 1e6:>7.1f} MB {(total - cp313) / 1e6:>7.1f} MB")
        for name, size in sorted(parts.items(), key=lambda item: -item[1]):
            print(f"    {size / 1e6:>7.2f} MB  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
