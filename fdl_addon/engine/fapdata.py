"""Reading FAP sets from user-editable JSON data files (viseme table, emotional database).

A FAP set is a JSON object whose keys are FAP names (``"open_jaw"``) or numbers (``"3"``) and whose
values are FAP units. Files may carry ``"_comment"`` keys, which are ignored.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import FDLInputError
from .faps import NUM_FAPS, fap

DATA_DIR = Path(__file__).with_name("data")


def load_json(path: Path) -> dict:
    """A JSON object from ``path``, or an FDLInputError naming the file and line."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise FDLInputError(f"cannot read file: {exc.strerror}", path) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FDLInputError(f"invalid JSON: {exc.msg}", path, exc.lineno) from None
    if not isinstance(data, dict):
        raise FDLInputError("expected a JSON object at the top level", path)
    return data


def fap_vector(fapset: dict, path=None, what: str = "FAP set") -> np.ndarray:
    """A 68-value array from ``{"open_jaw": 300, "31": 120, ...}``."""
    vec = np.zeros(NUM_FAPS)
    if not isinstance(fapset, dict):
        raise FDLInputError(f"{what} must be an object of FAP name -> value", path)
    for key, value in fapset.items():
        if key.startswith("_"):
            continue
        try:
            number = fap(key).number
        except KeyError as exc:
            raise FDLInputError(f"{what}: {exc.args[0]}", path) from None
        if number <= 2:
            raise FDLInputError(f"{what}: FAP {key!r} is high-level; give low-level FAPs (3..68)", path)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FDLInputError(f"{what}: value of {key!r} must be a number, got {value!r}", path)
        vec[number - 1] = float(value)
    return vec


def load_fapsets(path: Path, section: str) -> dict[str, np.ndarray]:
    """The named FAP sets under ``section`` of a data file."""
    data = load_json(path)
    sets = data.get(section)
    if not isinstance(sets, dict):
        raise FDLInputError(f"expected an object {section!r} of named FAP sets", path)
    return {name: fap_vector(values, path, f"{section} {name!r}") for name, values in sets.items()
            if not name.startswith("_")}
