"""vislandmark: recognise guide marks from brightness ratios across their edges.

The flow of one frame: :class:`LogTable` (log gray scale, thesis §4.1) -> :func:`extract_edges`
(gradient, one-pixel edges, contrast, §4.2-4.3) -> :func:`match_identifiers` (primary edge and
eq. 5-8, §5.1) -> :class:`Recognizer` (clusters, vertical verification, decision, §5.2) ->
:class:`Camera` bearings -> the vehicle's pose (:func:`locate`, :class:`PoseFilter`, App. A).
Frames come from :func:`open_source`; :mod:`vislandmark.synth` simulates them with truth.

``__all__`` lists the pipeline, the targets, the pose and the sources. Every other public name
lives in its stage's module (``vislandmark.pose.chi2_quantile``, ...); see ``ARCHITECTURE.md``.
"""

from . import _compat, synth
from .extraction import Edges, LogTable, extract_edges, to_gray
from .matching import Matches, match_identifier, match_identifiers
from .pose import (
    Association,
    Camera,
    DegenerateGeometry,
    InconsistentBearings,
    Location,
    Mark,
    MarkMap,
    Pose,
    PoseFilter,
    associate,
    locate,
    resect,
    resect_distance,
    triangulate3,
)
from .recognition import ClusterParams, Detection, Recognition, Recognizer
from .sources import SourceError, open_source, watch
from .targets import (
    EdgeSpec,
    Identifier,
    Target,
    TargetFileError,
    builtin_target,
    builtin_targets,
    load_target,
    parse_target,
    save_target,
    target_schema,
)
from .track import TrackRecord, track, write_track

__version__ = "0.2.0"

__all__ = [
    # the pipeline
    "LogTable",
    "to_gray",
    "Edges",
    "extract_edges",
    "Matches",
    "match_identifier",
    "match_identifiers",
    "ClusterParams",
    "Detection",
    "Recognition",
    "Recognizer",
    # the targets
    "EdgeSpec",
    "Identifier",
    "Target",
    "TargetFileError",
    "builtin_target",
    "builtin_targets",
    "load_target",
    "parse_target",
    "save_target",
    "target_schema",
    # the pose
    "Camera",
    "Mark",
    "MarkMap",
    "Pose",
    "PoseFilter",
    "Association",
    "associate",
    "Location",
    "locate",
    "resect",
    "resect_distance",
    "triangulate3",
    "DegenerateGeometry",
    "InconsistentBearings",
    # the sources
    "SourceError",
    "open_source",
    "watch",
    # recorded drives
    "TrackRecord",
    "track",
    "write_track",
    # the simulator
    "synth",
    "__version__",
]

_compat.MOVED_NAMES.update(
    {
        "Innovation": "vislandmark.pose",
        "MarkPrediction": "vislandmark.pose",
        "chi2_quantile": "vislandmark.pose",
        "distance_from_size": "vislandmark.pose",
        "pan_to_view": "vislandmark.pose",
        "predict_marks": "vislandmark.pose",
    }
)
_compat.install()


def __getattr__(name: str):
    import importlib

    module = _compat.MOVED_NAMES.get(name)
    if module is not None:
        _compat.warn_moved(f"vislandmark.{name}", f"{module}.{name}")
        return getattr(importlib.import_module(module), name)
    if f"vislandmark.{name}" in _compat.MOVED_MODULES:
        return importlib.import_module(f"vislandmark.{name}")
    raise AttributeError(f"module 'vislandmark' has no attribute {name!r}")
