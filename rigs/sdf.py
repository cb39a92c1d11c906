"""Signed-distance primitives and a surface-nets mesher for building the bundled heads (numpy only).

The heads are modelled as signed distance functions in face coordinates (+x the face's own left,
+y up, +z toward the viewer), meshed with naive surface nets on a regular grid and projected onto
the exact zero level set, so the surfaces come out smooth without any sculpting by hand.
Every function takes points as an ``(n, 3)`` array and returns ``(n,)`` distances (negative inside).
"""

from __future__ import annotations

import numpy as np


# -- primitives ---------------------------------------------------------------------------------
def sphere(p, centre, radius):
    return np.linalg.norm(p - np.asarray(centre, float), axis=1) - radius


def ellipsoid(p, centre, radii):
    """Approximate distance to an axis-aligned ellipsoid (exact on the surface, good near it)."""
    q = (p - np.asarray(centre, float)) / np.asarray(radii, float)
    k0 = np.linalg.norm(q, axis=1)
    k1 = np.linalg.norm(q / np.asarray(radii, float), axis=1)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)


def capsule(p, a, b, ra, rb=None):
    """Distance to a (tapered) capsule from ``a`` (radius ``ra``) to ``b`` (radius ``rb``)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    rb = ra if rb is None else rb
    ab = b - a
    t = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.linalg.norm(p - closest, axis=1) - (ra + (rb - ra) * t)


def rotated(p, centre, angles):
    """Points expressed in a frame rotated by Euler ``angles`` (x, y, z radians) about ``centre``."""
    ax, ay, az = angles
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    rot = rz @ ry @ rx
    c = np.asarray(centre, float)
    return (p - c) @ rot + c          # row vectors: (R^T (p - c)) for each point


def mirror_x(p):
    """Points with |x|, so a primitive placed on the left (+x) appears on both sides."""
    q = p.copy()
    q[:, 0] = np.abs(q[:, 0])
    return q


# -- combinators ----------------------------------------------------------------------------------
def smin(a, b, k):
    """Smooth union (polynomial smooth minimum with blend radius ``k``)."""
    if k <= 0:
        return np.minimum(a, b)
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1 - h) + a * h - k * h * (1 - h)


def smax(a, b, k):
    """Smooth intersection."""
    return -smin(-a, -b, k)


def subtract(a, b, k=0.0):
    """``a`` with ``b`` carved away (smoothly when ``k`` > 0)."""
    return smax(a, -b, k)


# -- meshing ------------------------------------------------------------------------------------
def _grid_axis(lo, hi, h):
    """Grid coordinates symmetric about the middle of [lo, hi], with an even point count."""
    n = int(np.ceil((hi - lo) / h)) + 1
    n += n % 2
    mid = 0.5 * (lo + hi)
    return mid + (np.arange(n) - (n - 1) / 2.0) * h


def surface_nets(field, lo, hi, h, project=3):
    """Mesh the zero level set of ``field`` inside the box ``lo``..``hi`` with cell size ``h``.

    Returns ``(verts (n, 3), quads (m, 4))`` with faces wound so normals point out of the solid
    (toward positive distance). Vertices are projected onto the level set ``project`` times.
    """
    xs, ys, zs = (_grid_axis(lo[i], hi[i], h) for i in range(3))
    gx, gy, gz = np.meshgrid(xs, ys, zs, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    f = field(pts).reshape(gx.shape)
    inside = f < 0
    nx, ny, nz = f.shape

    # Active cells: corners disagree in sign.
    corners = [inside[i:nx - 1 + i, j:ny - 1 + j, k:nz - 1 + k]
               for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    count = sum(c.astype(np.int8) for c in corners)
    active = (count > 0) & (count < 8)
    cell_index = -np.ones(active.shape, dtype=np.int64)
    ci, cj, ck = np.nonzero(active)
    cell_index[ci, cj, ck] = np.arange(len(ci))

    # Initial vertex: average of the edge crossings of each active cell.
    acc = np.zeros((len(ci), 3))
    num = np.zeros(len(ci))
    offsets = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1), (1, 1, 1)]
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if sum(abs(offsets[a][d] - offsets[b][d]) for d in range(3)) == 1]
    for a, b in edges:
        ia = (ci + offsets[a][0], cj + offsets[a][1], ck + offsets[a][2])
        ib = (ci + offsets[b][0], cj + offsets[b][1], ck + offsets[b][2])
        fa, fb = f[ia], f[ib]
        crossing = (fa < 0) != (fb < 0)
        t = np.where(crossing, fa / np.where(crossing, fa - fb, 1.0), 0.0)
        pa = np.stack([xs[ia[0]], ys[ia[1]], zs[ia[2]]], axis=1)
        pb = np.stack([xs[ib[0]], ys[ib[1]], zs[ib[2]]], axis=1)
        acc += np.where(crossing[:, None], pa + t[:, None] * (pb - pa), 0.0)
        num += crossing
    verts = acc / np.maximum(num, 1)[:, None]

    # One quad per grid edge with a sign change, joining the four cells around that edge.
    quads = []
    for axis in range(3):
        a1, a2 = [d for d in range(3) if d != axis]
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[axis] = slice(0, f.shape[axis] - 1)
        sl1[axis] = slice(1, f.shape[axis])
        change = inside[tuple(sl0)] != inside[tuple(sl1)]
        # Edges on the grid border have fewer than four cells around them.
        border = [slice(None)] * 3
        border[a1] = slice(1, f.shape[a1] - 1)
        border[a2] = slice(1, f.shape[a2] - 1)
        sub = np.zeros_like(change)
        sub[tuple(border)] = change[tuple(border)]
        ei = np.array(np.nonzero(sub))
        if ei.size == 0:
            continue
        flip = inside[tuple(ei)]                      # inside at the lower end: outward is +axis
        ring = []
        for d1, d2 in ((-1, -1), (0, -1), (0, 0), (-1, 0)):
            c = ei.copy()
            c[a1] += d1
            c[a2] += d2
            ring.append(cell_index[tuple(c)])
        ring = np.stack(ring, axis=1)
        # (a1, a2, axis) right-handed when axis follows a1, a2 cyclically.
        if (a1, a2) in ((1, 2), (2, 0), (0, 1)):
            ring = np.where(flip[:, None], ring, ring[:, ::-1])
        else:
            ring = np.where(flip[:, None], ring[:, ::-1], ring)
        quads.append(ring)
    quads = np.concatenate(quads) if quads else np.zeros((0, 4), np.int64)
    quads = quads[np.all(quads >= 0, axis=1)]
    for _ in range(project):
        verts = project_to_surface(field, verts, h)
    return verts, quads


def gradient(field, p, eps):
    g = np.empty_like(p)
    for d in range(3):
        dp = np.zeros(3)
        dp[d] = eps
        g[:, d] = (field(p + dp) - field(p - dp)) / (2 * eps)
    return g


def project_to_surface(field, p, h):
    """One Newton step toward the zero level set, limited to half a cell."""
    d = field(p)
    g = gradient(field, p, 0.05 * h)
    step = d[:, None] * g / np.maximum((g * g).sum(axis=1), 1e-12)[:, None]
    length = np.linalg.norm(step, axis=1)
    limit = np.minimum(1.0, 0.5 * h / np.maximum(length, 1e-12))
    return p - step * limit[:, None]


def uv_sphere(centre, radius, rings, segments, axis=(0.0, 0.0, 1.0)):
    """A UV sphere whose poles lie on ``axis`` through ``centre``; ``rings`` are polar angles from
    the front pole (0 < angle < pi). Returns verts, faces (quads and pole triangles) and the polar
    angle of each face's centre (for colouring iris and pupil)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.array([0.0, 1.0, 0.0]) if abs(axis[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, axis)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    rings = np.asarray(rings, float)
    phi = np.arange(segments) * 2 * np.pi / segments
    verts = [np.asarray(centre) + radius * axis]
    for th in rings:
        around = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v
        ring = np.cos(th) * axis[None, :] + np.sin(th) * around
        verts.extend(np.asarray(centre) + radius * ring)
    verts.append(np.asarray(centre) - radius * axis)
    verts = np.array(verts)
    faces, angles = [], []
    last = len(verts) - 1
    for s in range(segments):
        faces.append((0, 1 + s, 1 + (s + 1) % segments))
        angles.append(rings[0] / 2)
    for r in range(len(rings) - 1):
        a0, a1 = 1 + r * segments, 1 + (r + 1) * segments
        for s in range(segments):
            s1 = (s + 1) % segments
            faces.append((a0 + s, a1 + s, a1 + s1, a0 + s1))
            angles.append(0.5 * (rings[r] + rings[r + 1]))
    base = 1 + (len(rings) - 1) * segments
    for s in range(segments):
        faces.append((base + s, last, base + (s + 1) % segments))
        angles.append(0.5 * (rings[-1] + np.pi))
    return verts, faces, np.array(angles)
