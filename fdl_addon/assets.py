"""Where the bundled heads, the sample scene and the pictures (Head Setup's feature-point picture)
are: inside the package in an installed extension (``tools/build_extension.py`` stages them into
``fdl_addon/assets/``), and in the repository's ``rigs/``, ``sample_scenes/`` and ``pictures/`` in a
development checkout. Imports no ``bpy``."""

from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
#: Folder names inside ``fdl_addon/assets/`` -> the repository folder they are staged from.
FOLDERS = {"heads": "rigs", "sample_scenes": "sample_scenes", "pictures": "pictures"}
#: The bundled heads: menu name -> file.
HEADS = {"round": "round_head.blend", "long": "long_head.blend"}
SAMPLE_FDL = "sample.fdl"
#: Head Setup's reference picture of where the feature points lie (made by tools/render_fp_picture.py).
FP_PICTURE = "feature_points.png"


def folder(name: str) -> Path:
    """The folder holding the bundled ``name`` ("heads", "sample_scenes" or "pictures")."""
    packaged = PACKAGE / "assets" / name
    return packaged if packaged.is_dir() else PACKAGE.parent / FOLDERS[name]


def head_file(name: str) -> Path:
    """The ``.blend`` of a bundled head ("round" or "long")."""
    return folder("heads") / HEADS[name]


def sample_fdl() -> Path:
    """The bundled sample scene's main FDL file."""
    return folder("sample_scenes") / SAMPLE_FDL


def fp_picture() -> Path:
    """The reference picture of the feature points (it may be missing from a build without it)."""
    return folder("pictures") / FP_PICTURE
