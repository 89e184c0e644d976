"""Collision model, OMPL planning and the re-RRT* motion server."""
