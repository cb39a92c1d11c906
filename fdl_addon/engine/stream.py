"""The FAP stream: frames x 68 FAP values, a per-frame mask and a frame rate.

This is the one data structure every part of the project exchanges: modules produce streams, the
synchronisation module merges them, the ``.fap`` writer and the Blender baker consume them.
Values are float64 in FAP units (column ``k`` holds FAP ``k + 1``); the high-level FAP 1 (viseme)
and FAP 2 (expression) keep their 4 and 6 integer fields in separate arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .faps import NUM_FAPS


def _zeros(n: int, width: int, dtype) -> np.ndarray:
    return np.zeros((n, width), dtype=dtype)


@dataclass(eq=False)
class FapStream:
    """A sequence of FAP frames at a fixed frame rate."""

    values: np.ndarray                 # (n, 68) float64, FAP units
    mask: np.ndarray                   # (n, 68) bool, which FAPs each frame sets
    fps: float = 25.0
    name: str = "fdl"
    viseme: np.ndarray = field(default=None)      # (n, 4) int: select1 select2 blend def
    expression: np.ndarray = field(default=None)  # (n, 6) int: sel1 int1 sel2 int2 init def

    def __post_init__(self):
        self.values = np.asarray(self.values, dtype=np.float64)
        if self.values.ndim != 2 or self.values.shape[1] != NUM_FAPS:
            raise ValueError(f"FAP values must have shape (frames, {NUM_FAPS}), got {self.values.shape}")
        n = len(self.values)
        self.mask = np.asarray(self.mask, dtype=bool)
        if self.mask.shape != self.values.shape:
            raise ValueError("mask and values must have the same shape")
        self.viseme = _zeros(n, 4, np.int64) if self.viseme is None else np.asarray(self.viseme, np.int64)
        self.expression = (_zeros(n, 6, np.int64) if self.expression is None
                           else np.asarray(self.expression, np.int64))
        if self.viseme.shape != (n, 4) or self.expression.shape != (n, 6):
            raise ValueError("viseme must be (frames, 4) and expression (frames, 6)")
        if not self.fps > 0:
            raise ValueError(f"frame rate must be positive, got {self.fps}")

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def zeros(cls, n_frames: int, fps: float = 25.0, name: str = "fdl") -> FapStream:
        """A neutral stream: every value zero, nothing masked."""
        return cls(_zeros(n_frames, NUM_FAPS, np.float64), _zeros(n_frames, NUM_FAPS, bool), fps, name)

    @classmethod
    def from_values(cls, values: np.ndarray, fps: float = 25.0, name: str = "fdl") -> FapStream:
        """A stream whose mask marks every FAP that is non-zero anywhere, in every frame."""
        values = np.asarray(values, dtype=np.float64)
        used = np.any(values != 0, axis=0)
        return cls(values, np.broadcast_to(used, values.shape).copy(), fps, name)

    @classmethod
    def concat(cls, streams: list[FapStream]) -> FapStream:
        """Join streams end to end; they must share a frame rate."""
        if not streams:
            raise ValueError("nothing to concatenate")
        fps = streams[0].fps
        if any(abs(s.fps - fps) > 1e-9 for s in streams):
            raise ValueError("cannot concatenate streams with different frame rates")
        return cls(np.concatenate([s.values for s in streams]),
                   np.concatenate([s.mask for s in streams]), fps, streams[0].name,
                   np.concatenate([s.viseme for s in streams]),
                   np.concatenate([s.expression for s in streams]))

    # -- properties -------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return len(self.values)

    def __len__(self) -> int:
        return self.n_frames

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.n_frames / self.fps

    def animated(self) -> list[int]:
        """Sorted FAP numbers that are non-zero in some frame (FAP 1/2: any field non-zero)."""
        nums = [int(k) + 1 for k in np.flatnonzero(np.any(self.values != 0, axis=0)) if k >= 2]
        if np.any(self.viseme != 0):
            nums.append(1)
        if np.any(self.expression != 0):
            nums.append(2)
        return sorted(nums)

    def column(self, fap_number: int) -> np.ndarray:
        """The values of one FAP over time (a view)."""
        return self.values[:, fap_number - 1]

    # -- transforms -------------------------------------------------------------------------
    def __getitem__(self, key) -> FapStream:
        if isinstance(key, int):
            key = slice(key, key + 1 if key != -1 else None)
        if not isinstance(key, slice):
            raise TypeError("FapStream supports slicing by frames only")
        return FapStream(self.values[key].copy(), self.mask[key].copy(), self.fps, self.name,
                         self.viseme[key].copy(), self.expression[key].copy())

    def copy(self) -> FapStream:
        return self[:]

    def rounded(self) -> FapStream:
        """Values rounded to integers, as the ASCII ``.fap`` format stores them."""
        out = self.copy()
        out.values = np.rint(out.values)
        return out

    def resample(self, fps: float) -> FapStream:
        """The same motion at another frame rate: values interpolated linearly, masks and the
        high-level FAPs taken from the nearest source frame. Duration is kept."""
        if not fps > 0:
            raise ValueError(f"frame rate must be positive, got {fps}")
        n_out = max(1, int(round(self.n_frames * fps / self.fps)))
        if self.n_frames == 0:
            return FapStream.zeros(0, fps, self.name)
        t = np.arange(n_out) * (self.fps / fps)          # positions in source frames
        t = np.clip(t, 0, self.n_frames - 1)
        i0 = np.floor(t).astype(int)
        i1 = np.minimum(i0 + 1, self.n_frames - 1)
        w = (t - i0)[:, None]
        values = self.values[i0] * (1 - w) + self.values[i1] * w
        nearest = np.clip(np.rint(t).astype(int), 0, self.n_frames - 1)
        return FapStream(values, self.mask[nearest] | self.mask[i0], fps, self.name,
                         self.viseme[nearest], self.expression[nearest])

    def equals(self, other: FapStream, tol: float = 0.0) -> bool:
        """Same frame rate, frame count, mask, high-level FAPs and values (within ``tol``)."""
        return (abs(self.fps - other.fps) < 1e-9 and self.values.shape == other.values.shape
                and np.array_equal(self.mask, other.mask)
                and np.array_equal(self.viseme, other.viseme)
                and np.array_equal(self.expression, other.expression)
                and bool(np.all(np.abs(self.values - other.values) <= tol)))
