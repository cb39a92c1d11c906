"""Reading and writing ASCII MPEG-4 ``.fap`` files.

The writer emits the canonical layout that the reference encoder, Xface, Greta and VREng read::

    2.1 <name> <fps> <frames>
    <68 mask flags>                 # one mask line per frame
    <frame> [4 FAP 1 fields] [6 FAP 2 fields] <one integer per masked FAP 3..68>

The reader is tolerant of what real players write (``shared/interop/SOURCES.md``): ``#`` comments
and blank lines anywhere, header names with spaces, 69 mask flags, FAP 1/FAP 2 as a single number,
1-based frame numbers, fractional frame rates, missing frames (interpolated), float values.
Anything else is an error naming the file and line.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import FapFileError
from .faps import NUM_FAPS
from .stream import FapStream


@dataclass
class FapFile:
    """A parsed ``.fap`` file: its stream plus what the header and numbering said."""

    stream: FapStream
    version: str
    frame_base: int        # 0 or 1: the number of the file's first frame slot
    filled_frames: int     # frames missing from the file, filled by interpolation


# -- writing ------------------------------------------------------------------------------------
def _fps_text(fps: float) -> str:
    return str(int(fps)) if float(fps).is_integer() else f"{fps:.6g}"


def format_fap(stream: FapStream, name: str | None = None) -> str:
    """The ``.fap`` text for a stream; values are rounded to integers."""
    name = "_".join((name or stream.name or "fdl").split()) or "fdl"
    if not np.isfinite(stream.values).all():
        raise ValueError("the FAP stream holds non-finite values (NaN or infinity)")
    values = np.rint(stream.values).astype(np.int64)
    mask = stream.mask
    out = [f"2.1 {name} {_fps_text(stream.fps)} {stream.n_frames}\n"]
    # Frames mostly share one mask: format each run of equal masks in one go.
    changes = np.flatnonzero(np.any(mask[1:] != mask[:-1], axis=1)) + 1
    for start, stop in zip(np.r_[0, changes], np.r_[changes, stream.n_frames], strict=True):
        if start >= stop:
            continue
        m = mask[start]
        mask_line = " ".join("1" if bit else "0" for bit in m) + "\n"
        block = [np.arange(start, stop)[:, None]]
        if m[0]:
            block.append(stream.viseme[start:stop])
        if m[1]:
            block.append(stream.expression[start:stop])
        block.append(values[start:stop, 2:][:, m[2:]])
        for row in np.hstack(block).tolist():
            out.append(mask_line)
            out.append(" ".join(map(str, row)) + "\n")
    return "".join(out)


def write_atomic(path: str | os.PathLike, text: str, *, encoding: str = "utf-8", newline: str = "\n") -> None:
    """Write ``text`` to ``path`` so that readers see the old file or the whole new one, never a
    partial file: write a temporary file beside it, then rename. An existing file keeps its
    permissions; a new one gets the usual ones (0666 less the umask)."""
    path = Path(path)
    if path.exists():
        mode = path.stat().st_mode & 0o777
    else:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding=encoding, newline=newline) as fh:
            fh.write(text)
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_fap(stream: FapStream, path: str | os.PathLike, name: str | None = None) -> None:
    """Write ``stream`` to ``path`` atomically in the canonical ASCII layout."""
    write_atomic(path, format_fap(stream, name or Path(path).name), encoding="ascii")


# -- reading ------------------------------------------------------------------------------------
def _content_lines(text: str):
    for lineno, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            yield lineno, stripped.split()


def _number(token: str, path, lineno: int) -> float:
    try:
        value = float(token)
    except ValueError:
        raise FapFileError(f"expected a number, got {token!r}", path, lineno) from None
    if not np.isfinite(value):
        raise FapFileError(f"expected a finite number, got {token!r}", path, lineno)
    return value


_MASK_TOKENS = frozenset(("0", "1"))


def _numbers(tokens: list[str], path, lineno: int) -> np.ndarray:
    try:
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        values = np.array([_number(t, path, lineno) for t in tokens])   # names the bad token
    if not np.isfinite(values).all():
        bad = tokens[int(np.flatnonzero(~np.isfinite(values))[0])]
        raise FapFileError(f"expected a finite number, got {bad!r}", path, lineno)
    return values


def parse_fap(text: str, path: str | os.PathLike = "<fap>") -> FapFile:
    """Parse ``.fap`` text; errors carry ``path`` and the line number."""
    lines = _content_lines(text)
    try:
        lineno, header = next(lines)
    except StopIteration:
        raise FapFileError("empty file: no '.fap' header", path) from None
    if len(header) < 4:
        raise FapFileError(f"header must be '<version> <name> <fps> <frames>', got {' '.join(header)!r}",
                           path, lineno)
    version = header[0]
    _number(version, path, lineno)
    fps = _number(header[-2], path, lineno)
    count = _number(header[-1], path, lineno)
    if not fps > 0:
        raise FapFileError(f"frame rate must be positive, got {header[-2]}", path, lineno)
    if count < 0 or not count.is_integer():
        raise FapFileError(f"frame count must be a whole number, got {header[-1]}", path, lineno)
    name = " ".join(header[1:-2])

    numbers, masks, rows, visemes, exprs = [], [], [], [], []
    for mask_line, tokens in lines:
        if len(tokens) < NUM_FAPS or not _MASK_TOKENS.issuperset(tokens):
            raise FapFileError(f"expected a mask line of {NUM_FAPS} flags 0/1, got {len(tokens)} "
                               f"tokens starting {' '.join(tokens[:4])!r}", path, mask_line)
        mask = np.array([t == "1" for t in tokens[:NUM_FAPS]])
        try:
            lineno, vals = next(lines)
        except StopIteration:
            raise FapFileError("mask line without its value line", path, mask_line) from None
        frame_no = _number(vals[0], path, lineno)
        if frame_no < 0 or not frame_no.is_integer():
            raise FapFileError(f"frame number must be a whole number, got {vals[0]}", path, lineno)
        rest = _numbers(vals[1:], path, lineno)
        n_low = int(mask[2:].sum())
        m1, m2 = int(mask[0]), int(mask[1])
        row, vis, exp = np.zeros(NUM_FAPS), np.zeros(4, np.int64), np.zeros(6, np.int64)
        if len(rest) == 4 * m1 + 6 * m2 + n_low:
            k = 0
            if m1:
                vis[:] = rest[0:4]
                k = 4
            if m2:
                exp[:] = rest[k:k + 6]
                k += 6
        elif len(rest) == m1 + m2 + n_low:          # Greta/VREng: one number per high-level FAP
            k = 0
            if m1:
                vis[0] = rest[0]
                k = 1
            if m2:
                exp[0] = rest[k]
                k += 1
        else:
            raise FapFileError(f"frame {int(frame_no)}: the mask sets {n_low} FAPs"
                               f"{' plus FAP 1/2' if m1 or m2 else ''}, but the line has {len(rest)} "
                               f"values", path, lineno)
        row[2:][mask[2:]] = rest[k:]
        numbers.append(int(frame_no))
        masks.append(mask)
        rows.append(row)
        visemes.append(vis)
        exprs.append(exp)
    return _assemble(path, version, name, fps, int(count), numbers, masks, rows, visemes, exprs)


def _assemble(path, version, name, fps, count, numbers, masks, rows, visemes, exprs) -> FapFile:
    if not numbers:
        return FapFile(FapStream.zeros(0, fps, name), version, 0, 0)
    nums = np.array(numbers)
    # 1-based files (VREng) number their frames 1..count; 0-based ones 0..count-1.
    base = 1 if nums.min() >= 1 and nums.max() == count else 0
    index = nums - base
    n = max(count, int(index.max()) + 1)
    values, mask = np.zeros((n, NUM_FAPS)), np.zeros((n, NUM_FAPS), bool)
    vis, exp = np.zeros((n, 4), np.int64), np.zeros((n, 6), np.int64)
    values[index], mask[index] = np.array(rows), np.array(masks)
    vis[index], exp[index] = np.array(visemes), np.array(exprs)
    present = np.zeros(n, bool)
    present[index] = True
    missing = np.flatnonzero(~present)
    if len(missing):
        have = np.flatnonzero(present)
        prev = have[np.clip(np.searchsorted(have, missing) - 1, 0, len(have) - 1)]
        nxt = have[np.clip(np.searchsorted(have, missing), 0, len(have) - 1)]
        for col in range(NUM_FAPS):
            values[missing, col] = np.interp(missing, have, values[have, col])
        mask[missing] = mask[prev] & mask[nxt]        # before the first / after the last: held
        values[missing] *= mask[missing]
        vis[missing], exp[missing] = vis[prev], exp[prev]
    return FapFile(FapStream(values, mask, fps, name, vis, exp), version, base, len(missing))


def read_fap_file(path: str | os.PathLike) -> FapFile:
    """Read a ``.fap`` file with its header details."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise FapFileError(f"cannot read file: {exc.strerror}", path) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    if "\x00" in text:
        raise FapFileError("not a text file (binary data)", path)
    return parse_fap(text, path)


def read_fap(path: str | os.PathLike) -> FapStream:
    """Read a ``.fap`` file into a :class:`FapStream`."""
    return read_fap_file(path).stream
