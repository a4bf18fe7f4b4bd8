"""Input and output: BVH motion capture and recorded point clouds."""

from .bvh import BVHError, BVHWarning, Motion, UNITS, detect_scale, read_bvh, write_bvh

__all__ = ["BVHError", "BVHWarning", "Motion", "UNITS", "detect_scale", "read_bvh", "write_bvh"]
from .pointclouds import (PointCloudError, PointCloudSequence, load_point_clouds, read_ply, save_npz,  # noqa: E402
                          write_ply)

__all__ += ["PointCloudError", "PointCloudSequence", "load_point_clouds", "read_ply", "save_npz", "write_ply"]
