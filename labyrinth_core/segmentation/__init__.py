"""Finding primitives in observed games (the paper's "Finding Primitives In The Observation Data").

- `noise`: the camera model (`observe_with_noise`) and the smoothing the segmenter applies;
- `walls`: the maze's walls as arrays;
- `events`: wall contacts and other critical events, from geometry and the rolling model;
- `pieces`: the event sequence as free flight, rides along walls and stays in corners;
- `recognizers`: one search per primitive;
- `segmenter`: `segment_game(game, maze) -> Segmentation`;
- `primitives`: the five primitive types and `PrimitiveInstance`;
- `stats`: measurement against the teacher's labels. (Pictures of a segmentation are in `viz`.)
"""

from .events import ContactInterval, CriticalEvent, DetectorConfig
from .noise import observe_with_noise
from .recognizers import SegmenterConfig
from .segmenter import KINDS, Segmentation, segment_game

__all__ = [
    "KINDS",
    "ContactInterval",
    "CriticalEvent",
    "DetectorConfig",
    "Segmentation",
    "SegmenterConfig",
    "observe_with_noise",
    "segment_game",
]
