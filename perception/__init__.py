"""Perception: an RGB-D frame becomes a task state, areas and base-frame pose points."""
