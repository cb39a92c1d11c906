"""Controls for the look of a bake: gains, the mouth share while speaking, smoothing, and tables.

:class:`Look` holds the per-bake controls; an FDL scene sets them with the fields of
:data:`LOOK_FIELDS` and a caller overrides them per render (``render_scene(scene, look=...)``):

- ``visemeGain`` / ``expressionGain`` scale the speech mouth and the expressions (0..2);
- ``visemeShare`` is speech's share of the mouth while speaking (the paper's 0.75, i.e.
  ``F = (E + 3V) / 4``);
- ``smoothing`` softens the mouth and the expressions with a Gaussian of that many seconds
  (0: none). Lip closures (p/b/m, f/v) keep their full depth through gain and smoothing.

Tables: a JSON file with ``"visemes"`` and/or ``"expressions"`` sections, in the format of the
bundled ``data/visemes.json`` and ``data/expressions.json``, overrides the bundled entries it names.
The loader finds ``tables.json`` in the FDL's folder (the project) and ``<scene>.tables.json``
beside the FDL (the scene), then any files the ``tables`` field names, later files winning.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .errors import FDLInputError
from .fapdata import fap_vector, load_json
from .track import Track

#: FDL field -> (Look attribute, lowest, highest).
LOOK_FIELDS = {
    "visemeGain": ("viseme_gain", 0.0, 2.0),
    "expressionGain": ("expression_gain", 0.0, 2.0),
    "visemeShare": ("viseme_share", 0.0, 1.0),
    "smoothing": ("smoothing", 0.0, 0.5),
}

PROJECT_TABLES = "tables.json"
SCENE_TABLES_SUFFIX = ".tables.json"


@dataclass(frozen=True)
class Look:
    """Per-bake controls of the look; the defaults render the paper's scene unchanged."""

    viseme_gain: float = 1.0
    expression_gain: float = 1.0
    viseme_share: float = 0.75
    smoothing: float = 0.0          # seconds (Gaussian sigma)

    def with_(self, **changes) -> Look:
        """This look with some controls changed (None leaves a control as it is); checks ranges."""
        look = replace(self, **{k: float(v) for k, v in changes.items() if v is not None})
        for name, (attr, lo, hi) in LOOK_FIELDS.items():
            value = getattr(look, attr)
            if not lo <= value <= hi:           # also refuses NaN
                raise FDLInputError(f"{name} must be between {lo:g} and {hi:g}, got {value!r}")
        return look


def shaped(track: Track | None, gain: float, sigma_frames: float, columns=None) -> Track | None:
    """``track`` scaled by ``gain`` and smoothed (Gaussian, ``sigma_frames``) on ``columns`` (all when
    None); where its ``override`` pins FAPs, the original values stay."""
    if track is None or (gain == 1.0 and sigma_frames <= 0.0):
        return track
    cols = slice(None) if columns is None else list(columns)
    values, weight = track.values.copy(), track.weight.copy()
    original = track.values[:, cols]
    part = original * gain
    if sigma_frames > 0.0:
        part = _gaussian(part, sigma_frames)
        weight[:, cols] = _gaussian(weight[:, cols], sigma_frames)   # its fades in and out soften too
    if track.override is not None:
        pinned = np.clip(track.override[:, cols], 0.0, 1.0)
        part += pinned * (original - part)
    values[:, cols] = part
    return Track(values, weight, track.blink, track.override)


def _gaussian(values: np.ndarray, sigma: float) -> np.ndarray:
    """Each column smoothed along time, the ends held (edge padding)."""
    radius = max(1, int(np.ceil(3.0 * sigma)))
    x = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (x / sigma) ** 2)
    kernel /= kernel.sum()
    padded = np.pad(values, ((radius, radius), (0, 0)), mode="edge")
    out = np.empty_like(values)
    for j in range(values.shape[1]):
        column = padded[:, j]
        out[:, j] = np.convolve(column, kernel, mode="valid") if column.any() else 0.0
    return out


# -- tables --------------------------------------------------------------------------------------
def discovered_tables(fdl_path: Path) -> list[Path]:
    """The project's and the scene's table files beside an FDL file, those that exist."""
    found = [fdl_path.with_name(PROJECT_TABLES), fdl_path.with_name(fdl_path.stem + SCENE_TABLES_SUFFIX)]
    return [p for p in found if p.is_file()]


def table_sets(path: Path, section: str) -> dict[str, np.ndarray]:
    """The named FAP sets in ``section`` of a tables file (none when it has no such section)."""
    data = load_json(path)
    unknown = [k for k in data if not k.startswith("_") and k not in ("visemes", "expressions")]
    if unknown:
        raise FDLInputError(f"unknown section {unknown[0]!r} (a tables file holds 'visemes' and 'expressions')",
                            path)
    sets = data.get(section, {})
    if not isinstance(sets, dict):
        raise FDLInputError(f"{section!r} must be an object of named FAP sets", path)
    return {name: fap_vector(v, path, f"{section} {name!r}") for name, v in sets.items() if not name.startswith("_")}


def expression_database(databases=(), tables=()):
    """The bundled emotional database, then ``expressionDatabase`` files, then the tables files."""
    from .expressions import ExpressionDatabase

    db = ExpressionDatabase.load(list(databases))
    for path in tables:
        db = db.updated(table_sets(path, "expressions"))
    return db


def viseme_table(tables=()) -> np.ndarray:
    """(15, 68) viseme targets: the bundled table with the tables files' visemes over it."""
    from .visemes import VISEME_NAMES, viseme_number
    from .visemes import viseme_table as bundled

    table = bundled()
    for path in tables:
        for name, vector in table_sets(path, "visemes").items():
            number = viseme_number(name)
            if number is None:
                raise FDLInputError(f"unknown viseme {name!r} (known: {', '.join(VISEME_NAMES)})", path)
            table[number] = vector
    return table
