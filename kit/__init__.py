"""The student kit: files that ``whitted handout`` copies into every handout (package data, not imported by whitted).

``whitted_kit.py`` (Python, the standard library only) and ``whitted_kit.hpp``
(C++17, the standard library only) read a handout's JSON scene and write
ray-tree snapshots; ``example.py`` and ``example.cpp`` are minimal tracers on
them. ``README.md`` is the kit's own page.
"""
