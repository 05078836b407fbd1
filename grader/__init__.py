"""whitted.grader: student submissions against golden files.

The grader reads files only (images, ray-tree snapshots, manifests) through
:mod:`whitted.core`; it never imports the tracer or the compiler.
"""

from whitted.core.version import __version__ as _whitted_version

GRADER_VERSION = f"whitted {_whitted_version}, grader 1"
"""Goes into every grade's fingerprint: a rerun with another grader grades again rather than reuse."""
