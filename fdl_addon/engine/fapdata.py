"""Reading FAP sets from user-editable JSON data files (viseme table, emotional database).

A FAP set is a JSON object whose keys are FAP names (``"open_jaw"``) or numbers (``"3"``) and whose
values are FAP units. Files may carry ``"_comment"`` keys, which are ignored.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import checks
from .errors import FDLInputError
from .faps import NUM_FAPS, fap

DATA_DIR = Path(__file__).with_name("data")


#: Largest data file read (the bundled ones are a few kB).
MAX_JSON_BYTES = 8 * 1024 * 1024


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a number in JSON")


def load_json(path: Path) -> dict:
    """A JSON object from ``path`` (strict: UTF-8, no NaN or Infinity), or an FDLInputError naming
    the file and line."""
    try:
        if Path(path).stat().st_size > MAX_JSON_BYTES:
            raise FDLInputError(f"file is larger than {MAX_JSON_BYTES // (1024 * 1024)} MB", path)
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise FDLInputError(f"cannot read file: {exc.strerror}", path) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FDLInputError("file is not UTF-8 text", path, raw[:exc.start].count(b"\n") + 1) from None
    try:
        data = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise FDLInputError(f"invalid JSON: {exc.msg}", path, exc.lineno) from None
    except (ValueError, RecursionError) as exc:
        raise FDLInputError(f"invalid JSON: {exc if isinstance(exc, ValueError) else 'nested too deeply'}",
                            path) from None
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
            entry = fap(key)
        except KeyError as exc:
            raise FDLInputError(f"{what}: {exc.args[0]}", path) from None
        if entry.number <= 2:
            raise FDLInputError(f"{what}: FAP {checks.describe(key)} is high-level; give low-level FAPs (3..68)",
                                path)
        vec[entry.index] = checks.number(value, f"{what}: value of {entry.name}", -entry.limit, entry.limit, path)
    return vec


def load_fapsets(path: Path, section: str) -> dict[str, np.ndarray]:
    """The named FAP sets under ``section`` of a data file."""
    data = load_json(path)
    sets = data.get(section)
    if not isinstance(sets, dict):
        raise FDLInputError(f"expected an object {section!r} of named FAP sets", path)
    return {name: fap_vector(values, path, f"{section} {checks.describe(name)}") for name, values in sets.items()
            if not name.startswith("_")}
