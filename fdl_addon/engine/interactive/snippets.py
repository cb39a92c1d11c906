"""FDL snippets for the Interactive Module: a few lines of FDL turned into storyboard entries.

An application (or the paper's face tracker) describes a runtime reaction the way a scene file
would, e.g. ``eyes = {{"pursuit", "right", 17.0, "yes", 50}}`` or ``expressions = {{"joy", 50}}``.
The text runs in the same sandbox as scene files (:mod:`~fdl_addon.engine.sandbox`) and is checked
by the same storyboard parsers, so a bad snippet is one readable :class:`FDLScriptError`.
"""

from __future__ import annotations

from ..errors import FDLScriptError
from ..fdl import MAX_SCRIPT_BYTES
from ..sandbox import Sandbox
from ..storyboard import ExpressionEntry, EyeEntry, parse_expressions, parse_eyes

#: Globals a scene may define that a streamed snippet cannot use (the stream is already running).
_NOT_STREAMED = ("FDL", "Sentence")


def parse_snippet(text: str, name: str = "<snippet>",
                  expression_names: set[str] | None = None) -> list[EyeEntry | ExpressionEntry]:
    """The entries of an FDL snippet: its ``expressions`` first, then its ``eyes``.

    ``expression_names`` are the expressions the database knows (the bundled database when None).
    """
    if not isinstance(text, str):
        raise FDLScriptError(f"an FDL snippet must be text, got {type(text).__name__}", name)
    if len(text.encode("utf-8", "replace")) > MAX_SCRIPT_BYTES:
        raise FDLScriptError("snippet is too large", name)
    sandbox = Sandbox()
    sandbox.run(text, name)
    for global_name in _NOT_STREAMED:
        if sandbox.get(global_name) is not None:
            raise FDLScriptError(f"a streamed snippet may define only 'expressions' and 'eyes', "
                                 f"not '{global_name}'", name)
    raw_expressions, raw_eyes = sandbox.get("expressions"), sandbox.get("eyes")
    if raw_expressions is None and raw_eyes is None:
        raise FDLScriptError("the snippet defines neither 'expressions = {...}' nor 'eyes = {...}'", name)
    entries: list[EyeEntry | ExpressionEntry] = []
    if raw_expressions is not None:
        if expression_names is None:
            from ..expressions import ExpressionDatabase

            expression_names = set(ExpressionDatabase.load().names())
        entries.extend(parse_expressions(raw_expressions, expression_names, name))
    if raw_eyes is not None:
        entries.extend(parse_eyes(raw_eyes, name))
    return entries
