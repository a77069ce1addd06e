"""vislandmark: recognise guide marks from brightness ratios across their edges.

The flow of one frame: :class:`LogTable` (log gray scale, thesis §4.1) -> :func:`extract_edges`
(gradient, one-pixel edges, contrast, §4.2-4.3) -> :class:`Recognizer` (primary-edge matching,
vertical verification, decision, §5) -> :class:`Camera` bearings -> vehicle pose (App. A).
"""

from . import synth
from .camera import Camera
from .edges import Edges, extract_edges
from .localize import (
    Association,
    DegenerateGeometry,
    InconsistentBearings,
    Innovation,
    Location,
    Mark,
    MarkMap,
    MarkPrediction,
    Pose,
    PoseFilter,
    associate,
    chi2_quantile,
    distance_from_size,
    locate,
    pan_to_view,
    predict_marks,
    resect,
    resect_distance,
    triangulate3,
)
from .logtable import LogTable, to_gray
from .matching import Matches, match_identifier
from .recognizer import ClusterParams, Detection, Recognition, Recognizer
from .targets import (
    EdgeSpec,
    Identifier,
    Target,
    TargetFileError,
    builtin_target,
    builtin_targets,
    load_target,
    parse_target,
    target_schema,
)

__version__ = "0.1.0"

__all__ = [
    "Association",
    "Camera",
    "DegenerateGeometry",
    "InconsistentBearings",
    "Innovation",
    "Location",
    "Mark",
    "MarkMap",
    "MarkPrediction",
    "Pose",
    "PoseFilter",
    "associate",
    "chi2_quantile",
    "distance_from_size",
    "locate",
    "pan_to_view",
    "predict_marks",
    "resect",
    "resect_distance",
    "synth",
    "triangulate3",
    "ClusterParams",
    "Detection",
    "EdgeSpec",
    "Edges",
    "Identifier",
    "LogTable",
    "Matches",
    "Recognition",
    "Recognizer",
    "Target",
    "TargetFileError",
    "__version__",
    "builtin_target",
    "builtin_targets",
    "extract_edges",
    "load_target",
    "match_identifier",
    "parse_target",
    "target_schema",
    "to_gray",
]
