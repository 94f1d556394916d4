"""Former home of the shape helpers, kept so that ``from cdem.state import box,
regular_polygon`` (the README's first example before 2026-12-18) still works; they live
in :mod:`cdem.geometry`. The engine's state arrays are in :mod:`cdem.engine`."""

from cdem.geometry import box, edge_normals, polygon_properties, regular_polygon

__all__ = ["box", "edge_normals", "polygon_properties", "regular_polygon"]
