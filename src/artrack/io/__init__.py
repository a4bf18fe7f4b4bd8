"""Input and output: BVH motion capture, recorded point clouds, run folders."""

from ..errors import BVHError, BVHWarning, PointCloudError
from .bvh import UNITS, Motion, detect_scale, read_bvh, write_bvh
from .pointclouds import PointCloudSequence, load_point_clouds, read_ply, save_npz, write_ply

__all__ = ["BVHError", "BVHWarning", "Motion", "UNITS", "detect_scale", "read_bvh", "write_bvh",
           "PointCloudError", "PointCloudSequence", "load_point_clouds", "read_ply", "save_npz", "write_ply"]
