"""3D geometry of the scaled spring, its scales, the tension wire and the STIFF-FLOP module.

Built from the same ``Design`` as the model (``build_geometry``), posed from a model result at
any time index (``pose_from_result``), exported for printing (``export``). No viewer import.
"""

from .export import PARTS, export_part
from .parts import Geometry, MeshSettings, build_geometry, scale_count, tooth_height
from .pose import Pose, pose_at, pose_from_result

__all__ = [
    "PARTS",
    "Geometry",
    "MeshSettings",
    "Pose",
    "build_geometry",
    "export_part",
    "pose_at",
    "pose_from_result",
    "scale_count",
    "tooth_height",
]
