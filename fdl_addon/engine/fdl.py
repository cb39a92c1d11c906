"""Loading FDL scenes: the main ``FDL = {...}`` table and the storyboards it names.

An FDL scene is written as in the paper (§3.2)::

    FDL = { speakSound = "hello.wav", speakText = "hello.txt", expressionScript = "expressions.sb",
            head = "default", eyesScript = "eyes.sb", output = "animation" }

Storyboard files define ``expressions = {...}``, ``eyes = {...}`` or a viseme script
``Sentence = {...}``; the main file may also define them inline. ``"none"`` means absent; paths
are relative to the FDL file. Every file runs in its own :class:`~.sandbox.Sandbox`.

Fields beyond the paper's: ``speakTiming`` (the mouth's timing from a Rhubarb, Papagayo/Moho or
Praat TextGrid file, with or without ``speakSound``), ``speakText = "none"`` beside a
``speakSound`` (the words are recognised), ``visemeScript`` (a viseme script instead of speech), ``fps``,
``seed``, ``blending`` (``"coarticulation"`` or ``"linear"``), ``expressionDatabase`` (extra JSON
emotional databases), and ``head = "none"`` to switch the idle head motion off.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass, field
from pathlib import Path

from .errors import FDLScriptError
from .sandbox import Sandbox
from .storyboard import ExpressionEntry, EyeEntry, VisemeEntry, parse_expressions, parse_eyes, parse_visemes

MAX_SCRIPT_BYTES = 4 * 1024 * 1024
BLENDINGS = ("coarticulation", "linear")
HEAD_MODES = ("default", "none")

_ALIASES = {"speechSound": "speakSound", "speechText": "speakText"}
_FIELDS = ("speakSound", "speakText", "speakTiming", "expressionScript", "eyesScript", "visemeScript", "head",
           "output", "fps", "seed", "blending", "expressionDatabase")


@dataclass
class Speech:
    """A recording and its transcript (None: recognised), or a timing file (recording optional)."""

    sound: Path | None
    text: Path | None
    timing: Path | None = None


@dataclass
class Scene:
    """Everything an FDL scene asks for, validated, with absolute paths."""

    path: Path
    output: Path
    fps: float = 25.0
    seed: int = 0
    speech: Speech | None = None
    expressions: list[ExpressionEntry] = field(default_factory=list)
    eyes: list[EyeEntry] = field(default_factory=list)
    visemes: list[VisemeEntry] | None = None
    blending: str = "coarticulation"
    head: str = "default"
    databases: list[Path] = field(default_factory=list)


def run_script(path: Path) -> Sandbox:
    """Run one FDL/Lua file in a fresh sandbox."""
    try:
        size = path.stat().st_size
        if size > MAX_SCRIPT_BYTES:
            raise FDLScriptError(f"script is too large ({size} bytes)", path)
        raw = path.read_bytes()
    except OSError as exc:
        raise FDLScriptError(f"cannot read file: {exc.strerror}", path) from None
    if raw.startswith(b"\x1bLua"):
        raise FDLScriptError("binary (precompiled) Lua chunks are not allowed; give Lua source", path)
    try:
        source = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise FDLScriptError("file is not UTF-8 text", path, line) from None
    sandbox = Sandbox()
    sandbox.run(source, path)
    return sandbox


def _get(sandbox: Sandbox, name: str, path: Path):
    try:
        return sandbox.get(name)
    except ValueError as exc:
        raise FDLScriptError(f"'{name}': {exc}", path) from None


def _string_field(table: dict, name: str, path: Path) -> str | None:
    value = table.get(name)
    if value is None or value == "none":
        return None
    if not isinstance(value, str) or not value.strip():
        raise FDLScriptError(f"FDL.{name} must be a file name or \"none\", got {value!r}", path)
    return value


def _file_field(table: dict, name: str, base: Path, path: Path) -> Path | None:
    value = _string_field(table, name, path)
    if value is None:
        return None
    target = (base / value).resolve()
    if not target.is_file():
        raise FDLScriptError(f"FDL.{name}: file not found: {value} (looked in {base})", path)
    return target


def _storyboard(file: Path | None, main: Sandbox, main_path: Path, global_name: str):
    """The raw table ``global_name`` from ``file`` if given, else from the main script."""
    if file is not None:
        sandbox, where = run_script(file), file
        value = _get(sandbox, global_name, file)
        if value is None:
            raise FDLScriptError(f"the script defines no '{global_name} = {{...}}' table", file)
        return value, where
    return _get(main, global_name, main_path), main_path


def _number_field(table, name, path, default, kind=float):
    value = table.get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FDLScriptError(f"FDL.{name} must be a number, got {value!r}", path)
    if kind is int and value != int(value):
        raise FDLScriptError(f"FDL.{name} must be a whole number, got {value!r}", path)
    return kind(value)


def load_scene(path: str | os.PathLike, expression_names: set[str] | None = None) -> Scene:
    """Load and validate the FDL scene at ``path``.

    ``expression_names`` are the expressions the emotional database knows (the bundled database
    plus the scene's ``expressionDatabase`` files when None).
    """
    from .expressions import ExpressionDatabase
    from .visemes import viseme_number

    path = Path(path).resolve()
    base = path.parent
    main = run_script(path)
    table = _get(main, "FDL", path)
    if table is None:
        table = {}
        if all(_get(main, g, path) is None for g in ("expressions", "eyes", "Sentence")):
            raise FDLScriptError("no 'FDL = {...}' table (and no expressions, eyes or Sentence "
                                 "storyboard) in this script", path)
    if not isinstance(table, dict):
        raise FDLScriptError("'FDL' must be a table of named fields", path)
    for key in list(table):
        if key in _ALIASES:
            table[_ALIASES[key]] = table.pop(key)
        elif key not in _FIELDS:
            hint = difflib.get_close_matches(str(key), _FIELDS, n=1)
            raise FDLScriptError(f"unknown FDL field {key!r}" + (f" (did you mean {hint[0]!r}?)" if hint else ""),
                                 path)

    databases = table.get("expressionDatabase") or []
    if isinstance(databases, str):
        databases = [databases]
    db_paths = []
    for i, name in enumerate(databases, 1):
        if not isinstance(name, str):
            raise FDLScriptError(f"FDL.expressionDatabase entry {i} must be a file name", path)
        db_path = (base / name).resolve()
        if not db_path.is_file():
            raise FDLScriptError(f"FDL.expressionDatabase: file not found: {name}", path)
        db_paths.append(db_path)
    if expression_names is None:
        expression_names = set(ExpressionDatabase.load(db_paths).names())

    sound = _file_field(table, "speakSound", base, path)
    text = _file_field(table, "speakText", base, path)
    timing = _file_field(table, "speakTiming", base, path)
    if text is not None and sound is None:
        raise FDLScriptError("speakText needs a speakSound (the recording it transcribes)", path)

    raw, where = _storyboard(_file_field(table, "expressionScript", base, path), main, path, "expressions")
    expressions = parse_expressions(raw, expression_names, where) if raw is not None else []
    raw, where = _storyboard(_file_field(table, "eyesScript", base, path), main, path, "eyes")
    eyes = parse_eyes(raw, where) if raw is not None else []
    raw, where = _storyboard(_file_field(table, "visemeScript", base, path), main, path, "Sentence")
    visemes = parse_visemes(raw, viseme_number, where) if raw is not None else None

    blending = table.get("blending", "coarticulation")
    if blending not in BLENDINGS:
        raise FDLScriptError(f"FDL.blending must be one of {', '.join(BLENDINGS)}, got {blending!r}", path)
    head = table.get("head", "default")
    if head not in HEAD_MODES:
        raise FDLScriptError(f"FDL.head must be one of {', '.join(HEAD_MODES)}, got {head!r}", path)
    fps = _number_field(table, "fps", path, 25.0)
    if not 1.0 <= fps <= 240.0:
        raise FDLScriptError(f"FDL.fps must be between 1 and 240, got {fps}", path)
    output = _string_field(table, "output", path) or path.stem
    output_path = (base / output).resolve()
    if output_path.suffix.lower() != ".fap":
        output_path = output_path.with_name(output_path.name + ".fap")
    return Scene(path=path, output=output_path, fps=fps, seed=_number_field(table, "seed", path, 0, int),
                 speech=Speech(sound, text, timing) if sound or timing else None, expressions=expressions, eyes=eyes,
                 visemes=visemes, blending=blending, head=head, databases=db_paths)
