"""Motion: iiwa 14 model, QP Cartesian control, TOPP-RA timing, primitives, drivers."""
