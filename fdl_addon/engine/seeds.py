"""Random streams per module: each one derives from the scene seed and the module's name.

A module's stream depends on nothing else (not on which other modules a scene has, nor on their
order), so adding or removing a storyboard leaves every other module's animation as it was. The
offline scene renderer and the streaming engine both draw their seeds from here.
"""

from __future__ import annotations

import zlib

import numpy as np

#: Names of the random streams (the modules, and the idle head noise of synchronisation).
EXPRESSION, MOUTH, EYES, HEAD, IDLE = "expression", "mouth", "eyes", "head", "idle"


def module_seed(seed: int, name: str) -> int:
    """A 32-bit seed for module ``name`` under scene seed ``seed`` (any int, negative included)."""
    entropy = [int(seed) & (2**64 - 1), zlib.crc32(name.encode("utf-8"))]
    return int(np.random.SeedSequence(entropy).generate_state(1, np.uint32)[0])
