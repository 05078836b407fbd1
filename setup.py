"""The compiled engine's C++ extension (everything else about the package is in pyproject.toml).

The engine must compute NumPy's bits (tracer/compiled/__init__.py), so it is built without fast-math and
without contracting a * b + c into fused multiply-adds (-ffp-contract=off); -fno-math-errno and
-fno-trapping-math change no value (sqrt need not set errno; no floating-point traps are enabled), and -O3
vectorizes only what it may without reordering (30% faster than -O2 on the showcase). -g0 overrides the -g of
Python's own CFLAGS: no debugging information, a 129 KB library instead of 1.3 MB. It is optional: where
no C++ compiler is found the package installs without it and renders with the NumPy engine.
"""

from setuptools import Extension, setup

ENGINE = Extension(
    "whitted.tracer.compiled._engine",
    sources=["tracer/compiled/engine.cpp"],
    language="c++",
    extra_compile_args=["-std=c++17", "-g0", "-O3", "-ffp-contract=off", "-fno-fast-math", "-fno-finite-math-only", "-fno-math-errno", "-fno-trapping-math"],
    optional=True,
)

setup(ext_modules=[ENGINE])
