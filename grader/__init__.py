"""whitted.grader: student submissions against golden files.

The grader reads files only (images, ray-tree snapshots, manifests) through
:mod:`whitted.core`; it never imports the tracer or the compiler.
"""
