"""The compiled engine's C++ extension (everything else about the package is in pyproject.toml).

The engine must compute NumPy's bits (tracer/compiled/__init__.py), so it is built without fast-math and
without contracting a * b + c into fused multiply-adds. It is optional: where no C++ compiler is found the
package installs without it and renders with the NumPy engine.
"""

from setuptools import Extension, setup

ENGINE = Extension(
    "whitted.tracer.compiled._engine",
    sources=["tracer/compiled/engine.cpp"],
    language="c++",
    extra_compile_args=["-std=c++17", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fno-finite-math-only"],
    optional=True,
)

setup(ext_modules=[ENGINE])
