"""whitted's version, declared once: the package's metadata (pyproject.toml reads it from here), snapshots'
and manifests' ``generator``, the grader's fingerprints and the autograder's pins all use it."""

__version__ = "0.1.0"
