"""vislandmark: recognise guide marks from brightness ratios across their edges.

The flow of one frame: :class:`LogTable` (log gray scale, thesis §4.1) -> :func:`extract_edges`
(gradient, one-pixel edges, contrast, §4.2-4.3) -> :func:`match_identifiers` (primary edge and
eq. 5-8, §5.1) -> :class:`Recognizer` (clusters, vertical verification, decision, §5.2) ->
:class:`Camera` bearings -> the vehicle's pose (:func:`locate`, :class:`PoseFilter`, App. A).
Frames come from :func:`open_source`; :func:`watch` and :func:`track` run over them
(:mod:`vislandmark.apps`); :mod:`vislandmark.synth` simulates them with truth, imported on first
use (``vislandmark.synth``), so that ``import vislandmark`` stays quick.

``__all__`` lists the pipeline, the targets, the pose and the sources. Every other public name
lives in its stage's module (``vislandmark.pose.chi2_quantile``, ...); see ``ARCHITECTURE.md``.
"""

import importlib

from ._gray import to_gray
from .apps import watch
from .extraction import Edges, LogTable, extract_edges
from .matching import Matches, match_identifier, match_identifiers
from .pose import (
    Camera,
    DegenerateGeometry,
    InconsistentBearings,
    Mark,
    MarkMap,
    Pose,
    resect,
    resect_distance,
    triangulate3,
)
from .recognition import ClusterParams, Detection, Recognition, Recognizer
from .sources import SourceError, open_source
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

__version__ = "0.3.0"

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
    "Tracker",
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
    # the survey, the simulator and the mapping
    "survey",
    "synth",
    "mapping",
    "__version__",
]

LAZY_MODULES = ("synth", "mapping")
"""Subpackages imported on first use as attributes of the package."""

LAZY_NAMES = {
    "track": "apps.track",
    "write_track": "apps.track",
    "survey": "apps.survey",
    **{
        name: "tracking"
        for name in (
            "Association",
            "Location",
            "PoseFilter",
            "Tracker",
            "TrackRecord",
            "associate",
            "locate",
        )
    },
}
"""Names of the applications that import rosbags or GTSAM, and the tracking names
(:mod:`vislandmark.tracking`), imported on first use."""


def __getattr__(name: str):
    if name in LAZY_MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in LAZY_NAMES:
        return getattr(importlib.import_module(f"{__name__}.{LAZY_NAMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(LAZY_MODULES) | set(LAZY_NAMES))
