"""The FDL animation engine: FDL scripts -> modules -> synchronisation -> MPEG-4 FAP stream.

Pure Python + numpy; it never imports ``bpy``, ``mathutils`` or ``bpy_extras``. The names below are
imported on first use, so a command that needs none of them (``align``) does not pay for them.
"""

from importlib import import_module

from .errors import FapFileError, FDLInputError, FDLScriptError

_WHERE = {"FapStream": ".stream", "read_fap": ".fapfile", "read_fap_file": ".fapfile", "write_fap": ".fapfile"}

__all__ = ["FapStream", "read_fap", "read_fap_file", "write_fap", "FDLInputError", "FDLScriptError",
           "FapFileError"]


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_WHERE[name], __name__), name)
    globals()[name] = value
    return value
