"""Input and output: BVH motion capture and recorded point clouds."""

from .bvh import BVHError, Motion, UNITS, detect_scale, read_bvh, write_bvh

__all__ = ["BVHError", "Motion", "UNITS", "detect_scale", "read_bvh", "write_bvh"]
