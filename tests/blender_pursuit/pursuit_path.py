"""The known path of the "Following Faces" test video: where the face is in each stage."""

from fdl_addon.engine.interactive import synthetic
from fdl_addon.engine.interactive.synthetic import Stage

#: Raw (unmirrored) image positions: left half, upper half, lower right, then no face at all.
PATH = (
    Stage("left", 30, (-0.6, 0.0)),
    Stage("to_up", 6, (-0.6, 0.0), (0.0, -0.55)),
    Stage("up", 30, (0.0, -0.55)),
    Stage("to_downright", 6, (0.0, -0.55), (0.6, 0.5)),
    Stage("downright", 30, (0.6, 0.5)),
    Stage("hidden", 12, None),
)
SPANS = synthetic.stage_spans(PATH)
N_FRAMES = SPANS["hidden"][1]
