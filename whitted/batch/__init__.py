"""whitted.batch: assignment sets and the batch renders made from them.

An assignment folder (``assignment.toml`` and its USD scenes, ``docs/assignments.md``)
is read and checked by :mod:`.assignment`; :mod:`.golden` renders its cases on a
Dask cluster (:mod:`.scheduler`; each case a task run by :mod:`.worker`) into a
golden folder for the grader. This package sits above the stages, beside the
command line: it calls the compiler, the tracer and the core, and none of them
imports it.
"""
