"""Saving edited storyboards into a scene's own FDL files, keeping the user's Lua code.

:func:`save_storyboards` puts edited expression, eye and head storyboards back, for each
storyboard in this order:

1. replace its ``name = {...}`` table in the file that defines it (the ``expressionScript`` /
   ``eyesScript`` / ``headScript`` file, or the main file for inline storyboards), leaving every
   other line as it was;
2. when that table is computed (loops appending to it, helper functions) or missing, write the
   storyboard to a new file beside it and point the main file's ``FDL`` field at that file;
3. when the main file's ``FDL`` table is computed too, write a new main file beside it that holds
   the whole scene.

Each step is checked by loading the scene again; a step whose result does not load to exactly
the edited storyboards is undone and the next one tried, so a save never leaves a scene that
means something else. Unchanged storyboards are not written at all.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from . import luasource
from .errors import FDLInputError, FDLScriptError
from .fapfile import write_atomic
from .fdlwrite import (
    FORMATTERS,
    GLOBALS,
    INDENT,
    SCENE_ATTRS,
    expression_row,
    eye_row,
    format_scene,
    format_storyboard_file,
    format_table,
    head_row,
    lua_string,
)
from .storyboard import ExpressionEntry, EyeEntry, HeadEntry


@dataclass
class SaveResult:
    """What :func:`save_storyboards` did: the main FDL file to bake from now on (a new file when
    step 3 was needed), the files it changed, and the ones it created."""

    main: Path
    changed: list[Path] = field(default_factory=list)
    created: list[Path] = field(default_factory=list)


def read_text(path: Path) -> str:
    """A Lua file as text, line endings kept."""
    try:
        return path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise FDLScriptError(f"cannot read file: {exc.strerror}", path) from None
    except UnicodeDecodeError:
        raise FDLScriptError("file is not UTF-8 text", path) from None


def write_text(path: Path, text: str) -> None:
    """Write UTF-8 ``text`` atomically, keeping its line endings and the file's permissions."""
    write_atomic(path, text, newline="")


def _newline(text: str) -> str:
    return "\r\n" if "\r\n" in text else "\n"


def _normalised(entries) -> list:
    return [replace(e, index=i) for i, e in enumerate(entries, 1)]


def _free_name(path: Path) -> Path:
    """``name_edited.ext`` beside ``path`` (numbered when taken)."""
    candidate = path.with_name(f"{path.stem}_edited{path.suffix}")
    k = 2
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}_edited{k}{path.suffix}")
        k += 1
    return candidate


class _Transaction:
    """Files written so far, so that a failed attempt can be rolled back."""

    def __init__(self):
        self.backups: dict[Path, str | None] = {}

    def write(self, path: Path, text: str) -> None:
        if path not in self.backups:
            self.backups[path] = read_text(path) if path.exists() else None
        write_text(path, text)

    def absorb(self, other: _Transaction) -> None:
        """Take over ``other``'s backups (keeping the older backup of a file written twice)."""
        for path, text in other.backups.items():
            self.backups.setdefault(path, text)
        other.backups.clear()

    def rollback(self) -> None:
        for path, text in self.backups.items():
            if text is None:
                path.unlink(missing_ok=True)
            else:
                write_text(path, text)
        self.backups.clear()


def _replace_or_append(source: str, name: str, statement: str) -> str:
    replaced = luasource.replace_table(source, name, statement)
    if replaced is not None:
        return replaced
    newline = _newline(source)
    sep = "" if not source or source.endswith(("\n", "\r")) else newline
    return f"{source}{sep}{statement}{newline}"


def save_storyboards(scene_path: str | os.PathLike, expressions: Sequence[ExpressionEntry] | None = None,
                     eyes: Sequence[EyeEntry] | None = None, head: Sequence[HeadEntry] | None = None) -> SaveResult:
    """Save edited storyboards into the scene at ``scene_path`` (None leaves one unchanged).

    Returns where the result lives; raises :class:`FDLInputError` when the scene does not load
    before the save, or the edited storyboards are invalid (nothing is written then).
    """
    from .fdl import load_scene

    main = Path(scene_path).resolve()
    before = load_scene(main)
    given = {"expressions": expressions, "eyes": eyes, "head": head}
    expected = replace(before, **{a: _normalised(getattr(before, a)) for a in SCENE_ATTRS.values()})
    wanted = replace(expected, **{SCENE_ATTRS[n]: _normalised(e) for n, e in given.items() if e is not None})
    _check_entries(wanted, main)
    edits = {name: getattr(wanted, SCENE_ATTRS[name]) for name, entries in given.items()
             if entries is not None and getattr(wanted, SCENE_ATTRS[name]) != getattr(expected, SCENE_ATTRS[name])}
    result = SaveResult(main)
    done = _Transaction()
    for name, entries in edits.items():
        target = replace(expected, **{SCENE_ATTRS[name]: entries})
        for attempt in (_attempt_in_place, _attempt_beside):
            tx = _Transaction()
            try:
                files = attempt(main, name, entries, tx)
                if files is not None and _loads_as(main, target):
                    done.absorb(tx)
                    _merge(result.changed, files[0])
                    _merge(result.created, files[1])
                    break
            except FDLInputError:
                pass
            tx.rollback()
        else:
            done.rollback()
            return _save_new_main(main, wanted)
        expected = target
    return result


def _merge(into: list[Path], paths: list[Path]) -> None:
    into.extend(p for p in paths if p not in into)


def _save_new_main(main: Path, wanted) -> SaveResult:
    """Step 3: the whole scene in a new main file beside the old one."""
    new_main = _free_name(main)
    write_text(new_main, format_scene(wanted, new_main))
    if not _loads_as(new_main, wanted):
        new_main.unlink()
        raise FDLScriptError("could not write the edited storyboards back (the saved file does not load "
                             "to the same storyboards)", main)
    return SaveResult(new_main, created=[new_main])


def _check_entries(wanted, path: Path) -> None:
    """Validate the edited entries by formatting them and parsing them back, before any write."""
    from .look import expression_database
    from .sandbox import Sandbox
    from .storyboard import parse_expressions, parse_eyes, parse_head

    label = f"edited storyboard of {path.name}"
    tables = []
    for name, entries, row in (("expressions", wanted.expressions, expression_row),
                               ("eyes", wanted.eyes, eye_row), ("head", wanted.gestures, head_row)):
        rows = []
        for i, entry in enumerate(entries, 1):
            try:
                rows.append(row(entry))
            except (ValueError, TypeError, StopIteration) as exc:
                raise FDLScriptError(f"{name} entry {i}: incomplete or invalid entry ({exc})",
                                     label) from None
        tables.append(format_table(name, rows))
    sandbox = Sandbox()
    sandbox.run("\n".join(tables), label)
    known = set(expression_database(wanted.databases, wanted.tables).names())
    parse_expressions(sandbox.get("expressions"), known, label)
    parse_eyes(sandbox.get("eyes"), label)
    parse_head(sandbox.get("head"), label)


def _statement(name: str, entries, newline: str) -> str:
    return FORMATTERS[name](entries, newline)


def _attempt_in_place(main: Path, name: str, entries, tx) -> tuple[list, list] | None:
    """Step 1: replace the table where the loader reads it (append it to the main file when the
    storyboard is inline there but absent)."""
    target = _script_path(main, name)
    text = read_text(target)
    statement = _statement(name, entries, _newline(text))
    new = _replace_or_append(text, name, statement) if target == main else \
        luasource.replace_table(text, name, statement)
    if new is None:
        return None
    tx.write(target, new)
    return [target], []


def _attempt_beside(main: Path, name: str, entries, tx) -> tuple[list, list] | None:
    """Step 2: a new storyboard file beside the old one, named in the main file's FDL table."""
    source = _script_path(main, name)
    if source == main:
        source = main.with_name(f"{main.stem}_{name}.sb")
    new_file = _free_name(source) if source.exists() else source
    relative = Path(os.path.relpath(new_file, main.parent)).as_posix()
    main_text = _set_field(read_text(main), GLOBALS[name], relative)
    if main_text is None:
        return None
    tx.write(new_file, format_storyboard_file(**{name: entries}, comment=f"{name} edited in fdl_addon"))
    tx.write(main, main_text)
    return [main], [new_file]


def _script_path(main: Path, name: str) -> Path:
    """The file whose ``name`` table the loader reads: the file the main file's FDL table names
    for it (run the main file to find out, as the loader does), or the main file itself."""
    from .fdl import run_script

    table = run_script(main).get("FDL")
    if not isinstance(table, dict):
        return main
    value = table.get(GLOBALS[name])
    if not isinstance(value, str) or value == "none":
        return main
    return (main.parent / value).resolve()


def _set_field(source: str, field_name: str, value: str) -> str | None:
    """``source`` with ``FDL.field_name`` set to the string ``value`` (added when absent)."""
    span = luasource.field_span(source, "FDL", field_name)
    if span is not None:
        return source[:span[0]] + lua_string(value) + source[span[1]:]
    if luasource.has_field(source, "FDL", field_name):      # computed: cannot be set safely
        return None
    at = luasource.table_open_end(source, "FDL")
    if at is None:
        return None
    newline = _newline(source)
    return f"{source[:at]}{newline}{INDENT}{field_name} = {lua_string(value)},{source[at:]}"


def _loads_as(main: Path, wanted) -> bool:
    from .fdl import load_scene

    try:
        got = load_scene(main)
    except FDLInputError:
        return False
    return (all(_normalised(getattr(got, a)) == getattr(wanted, a) for a in SCENE_ATTRS.values())
            and got.look == wanted.look and got.tables == wanted.tables and got.visemes == wanted.visemes
            and got.speech == wanted.speech and got.fps == wanted.fps
            and got.seed == wanted.seed and got.blending == wanted.blending and got.head == wanted.head
            and got.output == wanted.output and got.databases == wanted.databases)
