"""A batch's output folder: per line ``NAME.fap``, ``NAME.tsv`` and ``NAME.sha256``, plus the report.

``NAME.sha256`` holds the fingerprint of the inputs, settings and engine the line's outputs were
made from (:func:`.line.fingerprint`); it is written last (each file atomically), so a line counts
as finished only when both its outputs are whole and belong to its current inputs. A line that
fails loses its old outputs: the folder never holds outputs that do not match the manifest.

``batch-report.csv`` lists every line of the last run: ``name,status,seconds,note`` with status
``done``, ``unchanged`` (skipped: finished before with the same fingerprint) or ``failed`` (note:
the one-line reason).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from ..fapfile import write_atomic
from .line import Outcome

REPORT_NAME = "batch-report.csv"
DONE, UNCHANGED, FAILED = "done", "unchanged", "failed"


def paths_of(out: Path, name: str) -> tuple[Path, Path, Path]:
    """The ``.fap``, ``.tsv`` and fingerprint record of line ``name``."""
    return out / f"{name}.fap", out / f"{name}.tsv", out / f"{name}.sha256"


def is_current(out: Path, name: str, key: str) -> bool:
    """Whether line ``name`` was finished from inputs and settings with fingerprint ``key``."""
    fap, tsv, record = paths_of(out, name)
    try:
        return record.read_text(encoding="ascii").strip() == key and fap.is_file() and tsv.is_file()
    except (OSError, UnicodeDecodeError):
        return False


def store(out: Path, outcome: Outcome) -> None:
    fap, tsv, record = paths_of(out, outcome.name)
    write_atomic(tsv, outcome.tsv)
    write_atomic(fap, outcome.fap)
    write_atomic(record, outcome.key + "\n")


def discard(out: Path, name: str) -> None:
    """Remove a failed line's outputs (the record first, so a half-removed line is never current)."""
    fap, tsv, record = paths_of(out, name)
    for path in (record, fap, tsv):
        path.unlink(missing_ok=True)


@dataclass(frozen=True)
class Entry:
    """One row of the report."""

    name: str
    status: str
    seconds: float = 0.0
    note: str = ""


def write_report(out: Path, entries: list[Entry], name: str = REPORT_NAME) -> Path:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["name", "status", "seconds", "note"])
    for e in entries:
        writer.writerow([e.name, e.status, f"{e.seconds:.3f}", e.note])
    path = out / name
    write_atomic(path, buffer.getvalue())
    return path


def summary(entries: list[Entry], seconds: float, workers: str) -> str:
    """The short human-readable table: counts, speed, then one row per failed line."""
    counts = {s: sum(e.status == s for e in entries) for s in (DONE, UNCHANGED, FAILED)}
    rate = f" ({counts[DONE] / seconds:.2f} lines/s)" if counts[DONE] and seconds > 0 else ""
    rows = [f"{len(entries)} lines in {seconds:.1f} s on {workers}: {counts[DONE]} {DONE}{rate}, "
            f"{counts[UNCHANGED]} {UNCHANGED}, {counts[FAILED]} {FAILED}"]
    failed = [e for e in entries if e.status == FAILED]
    width = max((len(e.name) for e in failed), default=0)
    rows += [f"  {'FAILED':<7} {e.name:<{width}}  {e.note}" for e in failed]
    return "\n".join(rows)
