"""Recognition (thesis §5.2, §7.1.2): clusters of finds, vertical verification, the decision."""

from .recognizer import ClusterParams, Detection, Recognition, Recognizer

__all__ = ["ClusterParams", "Detection", "Recognition", "Recognizer"]
