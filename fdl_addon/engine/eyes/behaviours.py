"""The gaze behaviours of the paper's eye script, as changes to the Eyes Alive parameters.

Queiroz et al. build every expressive behaviour by changing the statistical model's parameters
(direction, magnitude, interval) plus eyelids and head, not by adding dynamics [U: the GDL papers'
values could not be retrieved]. Each function below documents its changes; the numbers are [J]
stand-ins from ``shared/reference/gaze-expression-coarticulation-models.md`` §2-3.

Parameters. The paper's script shows ``{"concentration", 0.01, 50}``, ``{"discomfort", 0.99, 0.6,
500}``, ``{"distress", 0.5, 400}`` and ``{"ironic", 0.5, 50}`` without saying what the numbers mean.
[J] A behaviour's first parameter is its intensity i in 0..1 and its changes apply at strength
s = 0.5 + 0.5 i, so even ``concentration 0.01`` stays visibly a concentration (a behaviour named in a
script should show); ``discomfort``'s second parameter is its restlessness. ``default``'s parameter is
the share of time in mutual gaze.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..errors import FDLScriptError
from ..storyboard import EYE_SIGNATURES, GAZE_MODES, EyeEntry
from .eyelids import APERTURE, BLINK_RATE
from .saccades import BIN_ANGLES, DIRECTION_PERCENT, INTERVALS, MAG_CAP, MUTUAL_SHARE, IntervalLaw, normalised


@dataclass(frozen=True)
class GazeParams:
    """Everything a behaviour sets: saccade statistics, blinks, eyelid aperture and head."""

    behaviour: str
    mode: str                               # "talking" or "listening": which Eyes Alive tables
    mutual_share: float                     # share of time in mutual gaze
    direction_weights: tuple[float, ...]    # 8 bins at BIN_ANGLES, normalised
    magnitude_scale: float                  # gaze-away magnitudes x this
    magnitude_cap: float                    # degrees, after scaling
    mutual_interval: IntervalLaw
    away_interval: IntervalLaw
    blink_rate: float                       # per minute
    blink_slowness: float = 1.0             # blink duration x this
    lid_upper: float = 0.0                  # IRISD units, + lowers the upper lid (narrows)
    lid_lower: float = 0.0                  # IRISD units, + raises the lower lid (narrows)
    head_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)   # pitch down, yaw left, roll (degrees)
    head_side_random: bool = False          # yaw and roll of head_pose turn to a random side
    head_follow: bool = False               # lookTo / pursuit with "yes"
    roll_magnitude: float = 0.0             # ironic: the eye roll's size, degrees


def base_params(mode: str, behaviour: str = "default") -> GazeParams:
    """The Eyes Alive model of ``mode`` unchanged."""
    return GazeParams(
        behaviour=behaviour, mode=mode, mutual_share=MUTUAL_SHARE[mode],
        direction_weights=normalised(DIRECTION_PERCENT), magnitude_scale=1.0,
        magnitude_cap=MAG_CAP[mode], mutual_interval=INTERVALS[(mode, "mutual")],
        away_interval=INTERVALS[(mode, "away")], blink_rate=BLINK_RATE[mode])


def _biased(weights, factors: dict[float, float]) -> tuple[float, ...]:
    return normalised(w * factors.get(a, 1.0) for a, w in zip(BIN_ANGLES, weights, strict=True))


def _scaled(p: GazeParams, magnitude: float = 1.0, mutual: float = 1.0, away: float = 1.0) -> GazeParams:
    return replace(p, magnitude_scale=p.magnitude_scale * magnitude,
                   magnitude_cap=p.magnitude_cap * magnitude,
                   mutual_interval=p.mutual_interval.scaled(mutual),
                   away_interval=p.away_interval.scaled(away))


def default(mode: str, mutual_share: float) -> GazeParams:
    """``default(mode, p)``: the paper's talking/listening statistics with mutual-gaze share p."""
    return replace(base_params(mode), mutual_share=mutual_share)


def concentration(base: GazeParams, intensity: float) -> GazeParams:
    """Inward attention: few, small saccades biased down; narrowed eyes; head a little down.

    At strength s: mutual fixations x (1 + s) and away fixations x (1 + s/2) long; magnitudes
    x (1 - s/2); the downward bins (225, 270, 315 degrees) x (1 + s), upward ones x (1 - s/2); upper lid
    lowered by 15 % s and lower lid raised by 6 % s of the aperture; head pitched 4 s degrees down;
    blinks x (1 - s/2) as often (visual concentration suppresses blinking, cf. 4.5/min reading [V]).
    """
    s = 0.5 + 0.5 * intensity
    p = _scaled(base, magnitude=1.0 - 0.5 * s, mutual=1.0 + s, away=1.0 + 0.5 * s)
    down, up = 1.0 + s, 1.0 - 0.5 * s
    return replace(p, behaviour="concentration",
                   direction_weights=_biased(p.direction_weights, {225.0: down, 270.0: down, 315.0: down,
                                                                  45.0: up, 90.0: up, 135.0: up}),
                   lid_upper=0.15 * s * APERTURE, lid_lower=0.06 * s * APERTURE,
                   head_pose=(4.0 * s, 0.0, 0.0), blink_rate=p.blink_rate * (1.0 - 0.5 * s))


def discomfort(base: GazeParams, intensity: float, restlessness: float) -> GazeParams:
    """Uneasy gaze aversion: eyes avoid the partner, sideways, restless; more blinks; head turned away.

    At strength s = 0.5 + 0.5 intensity: mutual-gaze share x (1 - 0.7 s); the sideways bins (0, 180)
    x (1 + s) and the low diagonals (225, 315) x (1 + s/2); magnitudes x (1 - 0.3 s). Restlessness r
    (0..1) shortens every interval x (1 - r/2) and raises the blink rate x (1 + 0.8 r). The head turns
    2 + 2 s degrees of yaw to a random side, slightly down (1 s degrees). Lids stay neutral.
    """
    s, r = 0.5 + 0.5 * intensity, restlessness
    p = _scaled(base, magnitude=1.0 - 0.3 * s, mutual=1.0 - 0.5 * r, away=1.0 - 0.5 * r)
    side, low = 1.0 + s, 1.0 + 0.5 * s
    return replace(p, behaviour="discomfort", mutual_share=p.mutual_share * (1.0 - 0.7 * s),
                   direction_weights=_biased(p.direction_weights, {0.0: side, 180.0: side,
                                                                  225.0: low, 315.0: low}),
                   blink_rate=p.blink_rate * (1.0 + 0.8 * r),
                   head_pose=(1.0 * s, 2.0 + 2.0 * s, 0.0), head_side_random=True)


def distress(base: GazeParams, intensity: float) -> GazeParams:
    """Anxious darting: short fixations, larger saccades down and sideways; tense, widened eyes.

    At strength s: every interval x (1 - 0.4 s); magnitudes x (1 + 0.2 s); bins 0, 180, 225, 270 and
    315 degrees x (1 + s/2); mutual-gaze share x (1 - 0.4 s); upper lid raised by 8 % s of the aperture
    (widened; the brows of AU1+4 belong to the expression); blinks x (1 + s/2); head 3 s degrees down.
    """
    s = 0.5 + 0.5 * intensity
    p = _scaled(base, magnitude=1.0 + 0.2 * s, mutual=1.0 - 0.4 * s, away=1.0 - 0.4 * s)
    side = 1.0 + 0.5 * s
    return replace(p, behaviour="distress", mutual_share=p.mutual_share * (1.0 - 0.4 * s),
                   direction_weights=_biased(p.direction_weights, {0.0: side, 180.0: side, 225.0: side,
                                                                  270.0: side, 315.0: side}),
                   lid_upper=-0.08 * s * APERTURE, blink_rate=p.blink_rate * (1.0 + 0.5 * s),
                   head_pose=(3.0 * s, 0.0, 0.0))


def ironic(base: GazeParams, intensity: float) -> GazeParams:
    """An eye roll: one large look up that sweeps sideways and returns, under half-closed lids.

    The roll is 15 + 10 i degrees (the reference's 15-25) and plays once at the start; the entry then
    continues with the base statistics. Upper lid lowered by 30 % s of the aperture (half-closed);
    head tilted 4 s degrees of roll to the roll's side and lifted 1.5 s degrees; blinks 1.3 x slower.
    """
    s = 0.5 + 0.5 * intensity
    return replace(base, behaviour="ironic", roll_magnitude=15.0 + 10.0 * intensity,
                   lid_upper=0.30 * s * APERTURE, blink_slowness=1.3,
                   head_pose=(-1.5 * s, 0.0, 4.0 * s), head_side_random=True)


def _fail(entry: EyeEntry, message: str) -> FDLScriptError:
    return FDLScriptError(f"eyes entry {entry.index} ({entry.behaviour}): {message}")


def _check(entry: EyeEntry) -> None:
    kinds = EYE_SIGNATURES.get(entry.behaviour)
    if kinds is None and entry.behaviour != "rest":
        raise _fail(entry, f"unknown eye behaviour (known: {', '.join(EYE_SIGNATURES)})")
    if entry.frames <= 0:
        raise _fail(entry, f"duration must be a positive number of frames, got {entry.frames}")
    if kinds is None:
        return
    if kinds.count("param") != len(entry.params):
        raise _fail(entry, f"takes {kinds.count('param')} numeric parameters, got {len(entry.params)}")
    if any(not 0.0 <= v <= 1.0 for v in entry.params):
        raise _fail(entry, f"parameters must be between 0 and 1, got {entry.params}")
    if "direction" in kinds and (entry.direction is None or entry.magnitude is None):
        raise _fail(entry, "needs a direction and a magnitude")
    if "mode" in kinds and entry.mode not in GAZE_MODES:
        raise _fail(entry, f"mode must be one of {', '.join(GAZE_MODES)}, got {entry.mode!r}")


def behaviour_params(entry: EyeEntry, talking: bool = False) -> GazeParams:
    """The parameters of one storyboard entry; ``talking`` picks the base mode of non-default ones."""
    _check(entry)
    base = base_params("talking" if talking else "listening", entry.behaviour)
    name, args = entry.behaviour, entry.params
    if name == "default":
        return replace(default(entry.mode, args[0]), behaviour="default")
    if name == "concentration":
        return concentration(base, args[0])
    if name == "discomfort":
        return discomfort(base, args[0], args[1])
    if name == "distress":
        return distress(base, args[0])
    if name == "ironic":
        return ironic(base, args[0])
    if name in ("lookTo", "pursuit"):
        return replace(base, head_follow=entry.head)
    return base                                   # "rest": the primary position, head at rest
