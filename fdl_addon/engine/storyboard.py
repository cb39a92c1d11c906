"""Storyboard entries of an FDL scene, validated: expressions, eye behaviours, head gestures and visemes.

The FDL loader turns Lua tables into these plain dataclasses; every module downstream reads only
them. Validation happens here so that a bad entry is reported with its table, index and file
before any animation work starts.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import FDLScriptError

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
    """A positive whole number of frames."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, index, f"duration must be a number of frames, got {value!r}", path)
    if value != int(value):
        raise _fail(where, index, f"duration must be a whole number of frames, got {value!r}", path)
    if value <= 0:
        raise _fail(where, index, f"duration must be positive, got {value!r}", path)
    return int(value)


def _number(value, where, index, what, path) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, index, f"{what} must be a number, got {value!r}", path)
    return float(value)


def _entry_list(raw, where: str, path) -> list[list]:
    if not isinstance(raw, list):
        raise FDLScriptError(f"'{where}' must be a list of entries like {{\"name\", frames}}", path)
    for i, item in enumerate(raw, 1):
        if not isinstance(item, list) or not item:
            raise _fail(where, i, f"must be a list like {{\"name\", frames}}, got {item!r}", path)
        if not isinstance(item[0], str):
            raise _fail(where, i, f"the first value must be a name (a string), got {item[0]!r}", path)
    return raw


def parse_expressions(raw, known: set[str], path, where="expressions") -> list[ExpressionEntry]:
    """``{{"joy", 100}, {"sadness", 50, 0.5}, ...}``: name, frames and an optional intensity."""
    entries = []
    for i, item in enumerate(_entry_list(raw, where, path), 1):
        name = item[0]
        if name not in known:
            raise _fail(where, i, f"unknown expression {name!r} (known: {', '.join(sorted(known))})", path)
        if len(item) not in (2, 3):
            raise _fail(where, i, f"expected {{name, frames[, intensity]}}, got {len(item)} values", path)
        frames = check_frames(item[1], where, i, path)
        intensity = _number(item[2], where, i, "intensity", path) if len(item) == 3 else 1.0
        if not 0.0 <= intensity <= 2.0:
            raise _fail(where, i, f"intensity must be between 0 and 2, got {intensity}", path)
        entries.append(ExpressionEntry(name, frames, intensity, i))
    return entries


def parse_visemes(raw, lookup, path, where="Sentence") -> list[VisemeEntry]:
    """``{{"silence", 11}, {"a", 6}, ...}``; ``lookup(name)`` gives the viseme number or None."""
    entries = []
    for i, item in enumerate(_entry_list(raw, where, path), 1):
        number = lookup(item[0])
        if number is None:
            raise _fail(where, i, f"unknown viseme {item[0]!r}", path)
        if len(item) != 2:
            raise _fail(where, i, f"expected {{viseme, frames}}, got {len(item)} values", path)
        entries.append(VisemeEntry(item[0], number, check_frames(item[1], where, i, path), i))
    return entries


def parse_eyes(raw, path, where="eyes") -> list[EyeEntry]:
    """An eye storyboard; each behaviour's arguments are checked against :data:`EYE_SIGNATURES`."""
    entries = []
    for i, item in enumerate(_entry_list(raw, where, path), 1):
        name, args = item[0], item[1:]
        kinds = EYE_SIGNATURES.get(name)
        if kinds is None:
            raise _fail(where, i, f"unknown eye behaviour {name!r} (known: {', '.join(EYE_SIGNATURES)})", path)
        if len(args) != len(kinds):
            raise _fail(where, i, f"{name} takes {len(kinds)} arguments ({', '.join(kinds)}), "
                                  f"got {len(args)}", path)
        fields: dict = {"params": []}
        for kind, value in zip(kinds, args, strict=True):
            if kind == "direction":
                if value not in DIRECTIONS:
                    raise _fail(where, i, f"direction must be one of {', '.join(DIRECTIONS)}, got {value!r}", path)
                fields["direction"] = value
            elif kind == "magnitude":
                mag = _number(value, where, i, "magnitude", path)
                if not 0.0 <= mag <= 60.0:
                    raise _fail(where, i, f"magnitude must be 0..60 degrees, got {mag}", path)
                fields["magnitude"] = mag
            elif kind == "head":
                if value not in ("yes", "no"):
                    raise _fail(where, i, f"head must be \"yes\" or \"no\", got {value!r}", path)
                fields["head"] = value == "yes"
            elif kind == "mode":
                if value not in GAZE_MODES:
                    raise _fail(where, i, f"mode must be one of {', '.join(GAZE_MODES)}, got {value!r}", path)
                fields["mode"] = value
            elif kind == "param":
                p = _number(value, where, i, "parameter", path)
                if not 0.0 <= p <= 1.0:
                    raise _fail(where, i, f"{name} parameters must be between 0 and 1, got {p}", path)
                fields["params"].append(p)
            else:
                fields["frames"] = check_frames(value, where, i, path)
        fields["params"] = tuple(fields["params"])
        entries.append(EyeEntry(name, index=i, **fields))
    return entries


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
                degrees = _number(value, where, i, "degrees", path)
                if not 0.0 <= degrees <= MAX_HEAD_DEGREES:
                    raise _fail(where, i, f"degrees must be 0..{MAX_HEAD_DEGREES:g}, got {degrees:g}", path)
                fields["degrees"] = degrees
            elif kind in ("side", "direction"):
                allowed = TILT_SIDES if kind == "side" else TURN_DIRECTIONS
                if value not in allowed:
                    raise _fail(where, i, f"{name} direction must be one of {', '.join(allowed)}, got {value!r}",
                                path)
                fields["direction"] = value
            else:
                fields["frames"] = check_frames(value, where, i, path)
        entries.append(HeadEntry(name, index=i, **fields))
    return entries
