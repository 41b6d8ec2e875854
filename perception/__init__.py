"""Perception: an RGB-D frame becomes a task state, areas and base-frame pose points.

Modules: ``frames`` (RGBDFrame), ``intrinsics`` (CameraIntrinsics),
``transforms`` (4x4 rigid transforms), ``geometry`` (camera model,
projection, deprojection, the cell camera), ``profiles`` (bag profiles,
Table 5), ``render`` and ``synthetic`` (synthetic scenes), ``segmentation``,
``opening`` (Algorithm 2 and the polygon area), ``classifier`` (Eq. 1 and the
added rules), ``grids`` (pose-point layouts), ``settings``
(PerceptionSettings), ``pipeline`` (Perceiver), ``overlay``, ``cameras``
(sources), ``handeye`` (calibration), ``errors``.
"""
