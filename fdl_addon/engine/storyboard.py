"""Storyboard entries of an FDL scene, validated: expressions, eye behaviours, head gestures and visemes.

The FDL loader turns Lua tables into these plain dataclasses; every module downstream reads only
them. Validation happens here so that a bad entry is reported with its table, index and file
before any animation work starts.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import checks
from .errors import FDLScriptError
from .limits import MAX_SCENE_FRAMES, MAX_STORYBOARD_ENTRIES

#: The eight gaze directions of the Eyes Alive model, plus the primary position.
DIRECTIONS = ("left", "right", "up", "down", "upleft", "upright", "downleft", "downright", "center")

#: Direction angle in the face's image plane, degrees: 0 = the face's own left, 90 = up.
DIRECTION_ANGLES = {"left": 0.0, "upleft": 45.0, "up": 90.0, "upright": 135.0, "right": 180.0,
                    "downright": 225.0, "down": 270.0, "downleft": 315.0}


@dataclass(frozen=True)
class ExpressionEntry:
    """Play expression ``name`` for ``frames`` frames at ``intensity`` (1.0 = the database pose)."""

    name: str
    frames: int
    intensity: float = 1.0
    index: int = 0            # 1-based position in its storyboard, for messages


@dataclass(frozen=True)
class VisemeEntry:
    """Hold viseme ``viseme`` (0..14, 0 = silence) for ``frames`` frames; ``name`` as written."""

    name: str
    viseme: int
    frames: int
    index: int = 0


@dataclass(frozen=True)
class EyeEntry:
    """One eye behaviour of an eye storyboard, with its arguments checked.

    ``lookTo``/``pursuit``: direction, magnitude (degrees), head ("yes" -> True), frames.
    ``default``: mode ("talking"/"listening"), p (share of mutual gaze, 0..1), frames.
    ``concentration``/``distress``/``ironic``: one intensity ``params[0]``, frames.
    ``discomfort``: two parameters ``params``, frames.
    """

    behaviour: str
    frames: int
    index: int = 0
    direction: str | None = None
    magnitude: float | None = None
    head: bool = False
    mode: str | None = None
    params: tuple[float, ...] = ()


# behaviour -> argument kinds after the name; the last is always the duration in frames.
EYE_SIGNATURES: dict[str, tuple[str, ...]] = {
    "lookTo": ("direction", "magnitude", "head", "frames"),
    "pursuit": ("direction", "magnitude", "head", "frames"),
    "default": ("mode", "param", "frames"),
    "concentration": ("param", "frames"),
    "discomfort": ("param", "param", "frames"),
    "distress": ("param", "frames"),
    "ironic": ("param", "frames"),
}

GAZE_MODES = ("talking", "listening")


def _fail(where: str, index: int, message: str, path) -> FDLScriptError:
    return FDLScriptError(f"{where} entry {index}: {message}", path)


def check_frames(value, where: str, index: int, path) -> int:
    """A positive whole number of frames, within the scene length limit."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, index, f"duration must be a number of frames, got {checks.describe(value)}", path)
    if value != value or value in (float("inf"), float("-inf")):
        raise _fail(where, index, f"duration must be a finite number of frames, got {value}", path)
    if value != int(value):
        raise _fail(where, index, f"duration must be a whole number of frames, got {value!r}", path)
    if value <= 0:
        raise _fail(where, index, f"duration must be positive, got {value!r}", path)
    if value > MAX_SCENE_FRAMES:
        raise _fail(where, index, f"duration of {value:g} frames is over the limit of {MAX_SCENE_FRAMES}", path)
    return int(value)


def _number(value, where, index, what, path, low: float, high: float) -> float:
    return checks.number(value, f"{where} entry {index}: {what}", low, high, path, error=FDLScriptError)


def _entry_list(raw, where: str, path) -> list[list]:
    if not isinstance(raw, list):
        raise FDLScriptError(f"'{where}' must be a list of entries like {{\"name\", frames}}", path)
    if len(raw) > MAX_STORYBOARD_ENTRIES:
        raise FDLScriptError(f"'{where}' has {len(raw)} entries; the limit is {MAX_STORYBOARD_ENTRIES}", path)
    for i, item in enumerate(raw, 1):
        if not isinstance(item, list) or not item:
            raise _fail(where, i, f"must be a list like {{\"name\", frames}}, got {checks.describe(item)}", path)
        if not isinstance(item[0], str):
            raise _fail(where, i, f"the first value must be a name (a string), got {checks.describe(item[0])}",
                        path)
    return raw


def _total(entries: list, where: str, path) -> list:
    total = sum(e.frames for e in entries)
    if total > MAX_SCENE_FRAMES:
        raise FDLScriptError(f"'{where}' lasts {total} frames; the limit is {MAX_SCENE_FRAMES}", path)
    return entries


def parse_expressions(raw, known: set[str], path, where="expressions") -> list[ExpressionEntry]:
    """``{{"joy", 100}, {"sadness", 50, 0.5}, ...}``: name, frames and an optional intensity."""
    entries = []
    for i, item in enumerate(_entry_list(raw, where, path), 1):
        name = item[0]
        if name not in known:
            raise _fail(where, i, f"unknown expression {checks.describe(name)} "
                                  f"(known: {', '.join(sorted(known))})", path)
        if len(item) not in (2, 3):
            raise _fail(where, i, f"expected {{name, frames[, intensity]}}, got {len(item)} values", path)
        frames = check_frames(item[1], where, i, path)
        intensity = _number(item[2], where, i, "intensity", path, 0.0, 2.0) if len(item) == 3 else 1.0
        entries.append(ExpressionEntry(name, frames, intensity, i))
    return _total(entries, where, path)


def parse_visemes(raw, lookup, path, where="Sentence") -> list[VisemeEntry]:
    """``{{"silence", 11}, {"a", 6}, ...}``; ``lookup(name)`` gives the viseme number or None."""
    entries = []
    for i, item in enumerate(_entry_list(raw, where, path), 1):
        number = lookup(item[0])
        if number is None:
            raise _fail(where, i, f"unknown viseme {checks.describe(item[0])}", path)
        if len(item) != 2:
            raise _fail(where, i, f"expected {{viseme, frames}}, got {len(item)} values", path)
        entries.append(VisemeEntry(item[0], number, check_frames(item[1], where, i, path), i))
    return _total(entries, where, path)


def parse_eyes(raw, path, where="eyes") -> list[EyeEntry]:
    """An eye storyboard; each behaviour's arguments are checked against :data:`EYE_SIGNATURES`."""
    entries = []
    for i, item in enumerate(_entry_list(raw, where, path), 1):
        name, args = item[0], item[1:]
        kinds = EYE_SIGNATURES.get(name)
        if kinds is None:
            raise _fail(where, i, f"unknown eye behaviour {checks.describe(name)} "
                                  f"(known: {', '.join(EYE_SIGNATURES)})", path)
        if len(args) != len(kinds):
            raise _fail(where, i, f"{name} takes {len(kinds)} arguments ({', '.join(kinds)}), "
                                  f"got {len(args)}", path)
        fields: dict = {"params": []}
        for kind, value in zip(kinds, args, strict=True):
            if kind == "direction":
                if value not in DIRECTIONS:
                    raise _fail(where, i, f"direction must be one of {', '.join(DIRECTIONS)}, "
                                          f"got {checks.describe(value)}", path)
                fields["direction"] = value
            elif kind == "magnitude":
                fields["magnitude"] = _number(value, where, i, "magnitude", path, 0.0, 60.0)
            elif kind == "head":
                if value not in ("yes", "no"):
                    raise _fail(where, i, f"head must be \"yes\" or \"no\", got {checks.describe(value)}", path)
                fields["head"] = value == "yes"
            elif kind == "mode":
                if value not in GAZE_MODES:
                    raise _fail(where, i, f"mode must be one of {', '.join(GAZE_MODES)}, "
                                          f"got {checks.describe(value)}", path)
                fields["mode"] = value
            elif kind == "param":
                fields["params"].append(_number(value, where, i, f"{name} parameter", path, 0.0, 1.0))
            else:
                fields["frames"] = check_frames(value, where, i, path)
        fields["params"] = tuple(fields["params"])
        entries.append(EyeEntry(name, index=i, **fields))
    return _total(entries, where, path)


@dataclass(frozen=True)
class HeadEntry:
    """One head gesture of a head storyboard (``headScript`` or an inline ``head = {...}``).

    ``nod``/``shake``: ``degrees`` peak to peak, frames. ``tilt``: ``direction`` "left"/"right" (the
    face's own side), ``degrees`` of roll, frames. ``turn``: a gaze ``direction``, ``degrees``,
    frames. ``emphasis``: a quick ``degrees`` nod on each stressed word of the speech within its
    frames. ``still`` (no idle motion) and ``idle`` (the Perlin motion): frames only.
    """

    gesture: str
    frames: int
    index: int = 0
    degrees: float | None = None
    direction: str | None = None


# gesture -> argument kinds after the name; the last is always the duration in frames.
HEAD_SIGNATURES: dict[str, tuple[str, ...]] = {
    "nod": ("degrees", "frames"),
    "shake": ("degrees", "frames"),
    "tilt": ("side", "degrees", "frames"),
    "turn": ("direction", "degrees", "frames"),
    "emphasis": ("degrees", "frames"),
    "still": ("frames",),
    "idle": ("frames",),
}

TILT_SIDES = ("left", "right")
TURN_DIRECTIONS = tuple(d for d in DIRECTIONS if d != "center")
#: Largest head gesture, degrees (peak to peak for nods and shakes, the angle for tilts and turns).
MAX_HEAD_DEGREES = 60.0


def parse_head(raw, path, where="head") -> list[HeadEntry]:
    """A head storyboard; each gesture's arguments are checked against :data:`HEAD_SIGNATURES`."""
    entries = []
    for i, item in enumerate(_entry_list(raw, where, path), 1):
        name, args = item[0], item[1:]
        kinds = HEAD_SIGNATURES.get(name)
        if kinds is None:
            raise _fail(where, i, f"unknown head gesture {name!r} (known: {', '.join(HEAD_SIGNATURES)})", path)
        if len(args) != len(kinds):
            raise _fail(where, i, f"{name} takes {len(kinds)} arguments ({', '.join(kinds)}), got {len(args)}",
                        path)
        fields: dict = {}
        for kind, value in zip(kinds, args, strict=True):
            if kind == "degrees":
                fields["degrees"] = _number(value, where, i, "degrees", path, 0.0, MAX_HEAD_DEGREES)
            elif kind in ("side", "direction"):
                allowed = TILT_SIDES if kind == "side" else TURN_DIRECTIONS
                if value not in allowed:
                    raise _fail(where, i, f"{name} direction must be one of {', '.join(allowed)}, got {value!r}",
                                path)
                fields["direction"] = value
            else:
                fields["frames"] = check_frames(value, where, i, path)
        entries.append(HeadEntry(name, index=i, **fields))
    return _total(entries, where, path)
