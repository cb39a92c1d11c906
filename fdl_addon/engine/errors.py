"""Errors the engine raises for bad input: one readable message naming the file and line.

Every user-facing failure (malformed FDL, Lua error, broken ``.fap`` or ``.wav``) is an
:class:`FDLInputError`; the command line prints ``str(error)`` on one line and exits with 2.
"""

from __future__ import annotations

import os


class FDLInputError(Exception):
    """Bad input from a user file. ``str()`` gives ``file:line: message`` (parts when known)."""

    def __init__(self, message: str, path: str | os.PathLike | None = None, line: int | None = None):
        self.message = message
        self.path = os.fspath(path) if path is not None else None
        self.line = line
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.path:
            where = self.path + (f":{self.line}" if self.line else "")
            return f"{where}: {self.message}"
        return self.message


class FapFileError(FDLInputError):
    """A ``.fap`` file that cannot be read."""


class FDLScriptError(FDLInputError):
    """An FDL (Lua) script that fails to run or describes an invalid scene."""


class AudioError(FDLInputError):
    """A speech recording that cannot be used."""
