"""Perception: an RGB-D frame becomes a task state, areas and base-frame pose points.

Modules: ``frames`` (RGBDFrame), ``geometry`` (intrinsics, camera model,
projection), ``profiles`` (bag profiles, Table 5), ``render`` (synthetic
scenes), ``segmentation``, ``opening`` (Algorithm 2), ``classifier`` (Eq. 1),
``grids`` (pose points), ``pipeline`` (Perceiver), ``cameras`` (sources).
"""
