"""Eye Behaviour module: Eyes Alive saccades, the paper's gaze behaviours, eyelids, blinks, head follow.

``EyeModule`` renders an eye storyboard for a scene; ``EyeGenerator`` produces the same motion
incrementally for streaming use.
"""

from .behaviours import GazeParams, behaviour_params
from .generator import EyeFrames, EyeGenerator, EyeState
from .module import EyeModule

__all__ = ["EyeFrames", "EyeGenerator", "EyeModule", "EyeState", "GazeParams", "behaviour_params"]
