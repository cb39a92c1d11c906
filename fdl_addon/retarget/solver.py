"""Bounded linear least squares for shape-key weights, vectorised over frames (numpy only).

Each frame asks for key weights ``w`` in ``[0, upper]`` minimising ``|M w - t|^2 + lam |w|^2``, where
the columns of ``M`` are what each key does to the feature points (in FAP units) and ``t`` is the
frame's FAP values. All frames share ``M``, so the normal matrix ``A = M^T M + lam I`` is built once;
projected coordinate descent runs on every frame at once (one numpy operation per key and sweep),
then each group of frames with the same free set is solved exactly on it and kept where that stays
inside the bounds. The small ridge ``lam`` keeps keys that move no feature point at zero and makes
the problem strictly convex, so the minimum is unique.
"""

from __future__ import annotations

import numpy as np

#: Ridge, relative to the largest diagonal entry of ``M^T M``.
RIDGE = 1e-6
#: Coordinate-descent sweeps at most, and the weight change below which it stops early.
MAX_SWEEPS = 400
TOLERANCE = 1e-7


class BoundedSolver:
    """Solves ``min |M w - t|^2`` over ``0 <= w <= upper`` for many ``t`` at once."""

    def __init__(self, matrix, upper=None):
        m = np.asarray(matrix, float)
        if m.ndim != 2:
            raise ValueError("the key matrix must be two-dimensional (FAPs x keys)")
        self.matrix = m
        k = m.shape[1]
        self.upper = np.ones(k) if upper is None else np.asarray(upper, float).reshape(k)
        gram = m.T @ m
        scale = float(np.max(np.diag(gram))) if k else 0.0
        self.normal = gram + RIDGE * max(scale, 1e-12) * np.eye(k)
        self.diag = np.diag(self.normal).copy()

    def solve(self, targets) -> np.ndarray:
        """Weights ``(n, keys)`` for targets ``(n, FAPs)`` (or one ``(FAPs,)`` row -> ``(keys,)``)."""
        t = np.asarray(targets, float)
        single = t.ndim == 1
        t = np.atleast_2d(t)
        k = self.matrix.shape[1]
        if k == 0:
            return np.zeros((0,) if single else (len(t), 0))
        rhs = t @ self.matrix                                        # (n, k)
        w = np.clip(np.linalg.solve(self.normal, rhs.T).T, 0.0, self.upper)
        a = self.normal
        for _ in range(MAX_SWEEPS):
            biggest = 0.0
            for j in range(k):
                grad = w @ a[:, j] - rhs[:, j]
                new = np.clip(w[:, j] - grad / self.diag[j], 0.0, self.upper[j])
                change = np.abs(new - w[:, j])
                biggest = max(biggest, float(change.max()))
                w[:, j] = new
            if biggest < TOLERANCE:
                break
        w = self._polish(w, rhs)
        return w[0] if single else w

    def _polish(self, w, rhs):
        """Exact solve on each frame group's free set, kept where it stays within the bounds."""
        free = (w > 1e-9) & (w < self.upper - 1e-9)
        patterns, groups = np.unique(free, axis=0, return_inverse=True)
        groups = np.asarray(groups).reshape(-1)
        for g, pattern in enumerate(patterns):
            if not pattern.any():
                continue
            rows = np.flatnonzero(groups == g)
            f = np.flatnonzero(pattern)
            fixed = np.flatnonzero(~pattern)
            b = rhs[np.ix_(rows, f)] - w[np.ix_(rows, fixed)] @ self.normal[np.ix_(fixed, f)]
            exact = np.linalg.solve(self.normal[np.ix_(f, f)], b.T).T
            inside = np.all((exact >= -1e-9) & (exact <= self.upper[f] + 1e-9), axis=1)
            keep = rows[inside]
            w[np.ix_(keep, f)] = np.clip(exact[inside], 0.0, self.upper[f])
        return w

    def achieved(self, weights) -> np.ndarray:
        """The FAP values ``M w`` the weights give."""
        return np.asarray(weights, float) @ self.matrix.T

    def reach(self) -> tuple[np.ndarray, np.ndarray]:
        """Per FAP row, the smallest and largest value the keys can give it on their own."""
        scaled = self.matrix * self.upper[None, :]
        return np.minimum(scaled, 0.0).sum(axis=1), np.maximum(scaled, 0.0).sum(axis=1)
