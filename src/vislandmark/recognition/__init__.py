"""Recognition (thesis §5.2, §7.1.2): clusters of finds, vertical verification, the decision."""

from .clustering import ClusterParams
from .decision import Detection
from .recognizer import Recognition, Recognizer

__all__ = ["ClusterParams", "Detection", "Recognition", "Recognizer"]
