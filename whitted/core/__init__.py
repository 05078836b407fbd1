"""whitted.core: what every stage shares, and nothing above it.

* :mod:`~whitted.core.ir`: the scene IR, the contract between compiler and tracer;
* :mod:`~whitted.core.trace_format`: the ray-tree snapshot format (read from untrusted files too);
* :mod:`~whitted.core.image_io` and :mod:`~whitted.core.colours`: images and their encodings;
* :mod:`~whitted.core.diagnostics` and :mod:`~whitted.core.files`: messages and atomic writes.

Nothing here imports a stage (``compiler``, ``tracer``, ``grader``) or ``pxr``.
"""
