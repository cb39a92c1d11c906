"""Finding and replacing top-level statements in Lua source text, without running it.

Storyboard editing writes tables back into the user's own FDL files. To keep the rest of a file
(comments, computed entries, helper functions) byte for byte, this module tokenises Lua just far
enough to locate ``name = { ... }`` at the top level of a chunk, and the string value of a field
inside such a table (``FDL = { eyesScript = "eyes.sb" }``). It never evaluates anything: callers
check the edited text by loading it (see :mod:`.fdlwrite`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NUMBER = re.compile(r"0[xX][0-9a-fA-F.]+(?:[pP][+-]?\d+)?|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_LONG_OPEN = re.compile(r"\[(=*)\[")
_SYMBOLS = ("...", "..", "==", "~=", "<=", ">=", "<<", ">>", "//", "::")
_OPENERS = {"function", "do", "if", "repeat"}      # `while`/`for` open with their `do`
_CLOSERS = {"end", "until"}


@dataclass(frozen=True)
class Token:
    """One Lua token: ``kind`` is name, number, string or op; ``start``/``end`` index the source."""

    kind: str
    text: str
    start: int
    end: int


def _long_bracket_end(source: str, pos: int) -> int | None:
    """End index of a long bracket ``[==[ ... ]==]`` starting at ``pos``, or None."""
    match = _LONG_OPEN.match(source, pos)
    if match is None:
        return None
    close = "]" + match.group(1) + "]"
    end = source.find(close, match.end())
    if end < 0:
        raise ValueError("unfinished long string or comment")
    return end + len(close)


def _quoted_end(source: str, pos: int) -> int:
    quote, i = source[pos], pos + 1
    while i < len(source):
        ch = source[i]
        if ch == "\\":
            i += 2
            continue
        if ch == quote:
            return i + 1
        if ch == "\n":
            break
        i += 1
    raise ValueError("unfinished string")


def tokenize(source: str) -> list[Token]:
    """The tokens of ``source`` (comments and white space dropped). ValueError on unfinished
    strings or comments; anything else unknown becomes a one-character op token."""
    tokens, i, n = [], 0, len(source)
    if source.startswith("#"):                        # a shebang line
        i = source.find("\n") if "\n" in source else n
    while i < n:
        ch = source[i]
        if ch.isspace():
            i += 1
        elif source.startswith("--", i):
            end = _long_bracket_end(source, i + 2)
            if end is None:
                newline = source.find("\n", i)
                end = n if newline < 0 else newline
            i = end
        elif ch in "\"'":
            end = _quoted_end(source, i)
            tokens.append(Token("string", source[i:end], i, end))
            i = end
        elif ch == "[" and (end := _long_bracket_end(source, i)) is not None:
            tokens.append(Token("string", source[i:end], i, end))
            i = end
        elif (m := _NAME.match(source, i)) is not None:
            tokens.append(Token("name", m.group(), i, m.end()))
            i = m.end()
        elif (m := _NUMBER.match(source, i)) is not None:
            tokens.append(Token("number", m.group(), i, m.end()))
            i = m.end()
        else:
            op = next((s for s in _SYMBOLS if source.startswith(s, i)), ch)
            tokens.append(Token("op", op, i, i + len(op)))
            i += len(op)
    return tokens


def _matching_brace(tokens: list[Token], open_index: int) -> int | None:
    depth = 0
    for j in range(open_index, len(tokens)):
        tok = tokens[j]
        if tok.kind == "op" and tok.text in "({[":
            depth += 1
        elif tok.kind == "op" and tok.text in ")}]":
            depth -= 1
            if depth == 0:
                return j if tok.text == "}" else None
    return None


def _top_level_assignments(tokens: list[Token], name: str) -> list[tuple[int, int]]:
    """(name token index, closing brace index) of every top-level ``name = {...}``."""
    found, block, nesting = [], 0, 0
    for j, tok in enumerate(tokens):
        if tok.kind == "name":
            if tok.text in _OPENERS:
                block += 1
            elif tok.text in _CLOSERS:
                block -= 1
        elif tok.kind == "op" and tok.text in "({[":
            nesting += 1
        elif tok.kind == "op" and tok.text in ")}]":
            nesting -= 1
        if block or nesting or tok.kind != "name" or tok.text != name:
            continue
        before = tokens[j - 1] if j else None
        if before is not None and (before.text in (".", ":", "local", ",") and before.kind in ("op", "name")):
            continue
        if j + 2 < len(tokens) and tokens[j + 1].text == "=" and tokens[j + 2].text == "{":
            close = _matching_brace(tokens, j + 2)
            if close is not None:
                found.append((j, close))
    return found


def table_span(source: str, name: str) -> tuple[int, int] | None:
    """Character span of the single top-level statement ``name = { ... }`` in ``source``, or None
    when there is none, more than one, or the source cannot be tokenised."""
    try:
        tokens = tokenize(source)
    except ValueError:
        return None
    found = _top_level_assignments(tokens, name)
    if len(found) != 1:
        return None
    first, close = found[0]
    return tokens[first].start, tokens[close].end


def replace_table(source: str, name: str, statement: str) -> str | None:
    """``source`` with its top-level ``name = {...}`` replaced by ``statement`` (None if not found)."""
    span = table_span(source, name)
    if span is None:
        return None
    return source[:span[0]] + statement + source[span[1]:]


def _field_hits(tokens: list[Token], first: int, close: int, field: str) -> list[int]:
    """Token indices of ``field =`` keys directly inside the table between ``first`` and ``close``."""
    depth, hits = 0, []
    for j in range(first + 2, close):
        tok = tokens[j]
        if tok.kind == "op" and tok.text in "({[":
            depth += 1
        elif tok.kind == "op" and tok.text in ")}]":
            depth -= 1
        elif depth == 1 and tok.kind == "name" and tok.text == field and tokens[j + 1].text == "=" \
                and tokens[j - 1].text in ("{", ",", ";"):
            hits.append(j)
    return hits


def _single_table(source: str, table: str):
    try:
        tokens = tokenize(source)
    except ValueError:
        return None
    found = _top_level_assignments(tokens, table)
    return (tokens, *found[0]) if len(found) == 1 else None


def has_field(source: str, table: str, field: str) -> bool:
    """Whether the single top-level ``table = {...}`` has a ``field = ...`` key (any value)."""
    found = _single_table(source, table)
    return found is not None and bool(_field_hits(*found, field))


def field_span(source: str, table: str, field: str) -> tuple[int, int] | None:
    """Span of the string literal in ``table = { ..., field = "value", ... }`` (a direct field of
    the single top-level table, not of a nested one), or None."""
    found = _single_table(source, table)
    if found is None:
        return None
    tokens = found[0]
    hits = _field_hits(*found, field)
    if len(hits) != 1 or tokens[hits[0] + 2].kind != "string":
        return None
    value, after = tokens[hits[0] + 2], tokens[hits[0] + 3]
    if after.text not in (",", ";", "}"):           # "a" .. "b": an expression, not a literal
        return None
    return value.start, value.end


def table_open_end(source: str, table: str) -> int | None:
    """Index just after the ``{`` of the single top-level ``table = {``, or None."""
    span = table_span(source, table)
    if span is None:
        return None
    return source.index("{", span[0]) + 1
