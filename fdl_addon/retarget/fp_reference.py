"""Where each MPEG-4 feature point lies on a face, in words (numpy-free, bpy-free).

``data/feature_points.json`` holds the 84 points of groups 2-11: a short name for labels (``3.5``
-> "pupil L") and the standard's description with a hint for marking a mesh ("centre of the left
pupil (the front of the left eyeball)"). Its source is the feature-point list of the project's
MPEG-4 reference (``../shared/reference/mpeg4-facial-animation.md`` section 3); the file's
``_comment`` says so. Head Setup's overlay and panel take their labels and hints from here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

DATA = Path(__file__).with_name("data") / "feature_points.json"


@dataclass(frozen=True)
class FeaturePoint:
    id: str                       # "3.5"
    name: str                     # "pupil L"
    where: str                    # "centre of the left pupil ..."

    @property
    def label(self) -> str:
        return f"{self.id} {self.name}".rstrip()

    @property
    def hint(self) -> str:
        return f"{self.label}: {self.where}"


@cache
def points() -> dict[str, FeaturePoint]:
    """Every described feature point by id."""
    table = json.loads(DATA.read_text(encoding="utf-8"))["points"]
    return {fp: FeaturePoint(fp, entry["name"], entry["where"]) for fp, entry in table.items()}


def describe(fp: str) -> FeaturePoint:
    """The description of ``fp``; a point the table lacks gets its id as its name."""
    return points().get(fp) or FeaturePoint(fp, "", "a feature point the MPEG-4 table does not describe")
