"""The FDL animation engine: FDL scripts -> modules -> synchronisation -> MPEG-4 FAP stream.

Pure Python + numpy; it never imports ``bpy``, ``mathutils`` or ``bpy_extras``. The names below are
imported on first use, so a command that needs none of them (``align``) does not pay for them.
"""

from .errors import FapFileError, FDLInputError, FDLScriptError
from .lazy import first_use

_WHERE = {"FapStream": ".stream", "read_fap": ".fapfile", "read_fap_file": ".fapfile", "write_fap": ".fapfile"}

__all__ = ["FapStream", "read_fap", "read_fap_file", "write_fap", "FDLInputError", "FDLScriptError",
           "FapFileError"]

__getattr__ = first_use(__name__, _WHERE, globals())
