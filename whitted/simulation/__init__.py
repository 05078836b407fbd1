"""The process simulation, drawn: ray trees as SVG (three panels) and PLY.

Drawings are made from a ray-tree snapshot (``whitted.core.trace_format``)
alone, the objects included (its scene header's ``objects``), so a snapshot
written by any tracer can be drawn the same way.
"""
