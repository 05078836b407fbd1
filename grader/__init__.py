"""grader: scores student images and ray-tree snapshots against golden files.

It reads files only (images, snapshots, manifests) and never imports the
tracer. The grading commands arrive with the grading work; this package is the
place they live.
"""
