"""The FDL animation engine: FDL scripts -> modules -> synchronisation -> MPEG-4 FAP stream.

Pure Python + numpy; it never imports ``bpy``, ``mathutils`` or ``bpy_extras``.
"""

from .errors import FapFileError, FDLInputError, FDLScriptError
from .fapfile import read_fap, read_fap_file, write_fap
from .stream import FapStream

__all__ = ["FapStream", "read_fap", "read_fap_file", "write_fap", "FDLInputError", "FDLScriptError",
           "FapFileError"]
