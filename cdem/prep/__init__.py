"""Sample preparation: the cohesive network (and, later, deposition, polygons, compaction)."""
