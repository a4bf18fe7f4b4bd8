"""Figures and videos: every picture artrack draws. Matplotlib is imported lazily by each module."""
