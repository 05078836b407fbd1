"""The start-up benchmark's reading of ``python -X importtime`` (the timings themselves are not tested)."""

import bench_startup

REPORT = """\
import time: self [us] | cumulative | imported package
import time:       100 |        100 | site
import time:        40 |         40 |       numpy._core
import time:        30 |         70 |     numpy.lib
import time:        20 |         90 |   numpy
import time:        10 |        100 | whitted.core.ir
import time:         5 |          5 |   pxr.Tf
import time:         7 |         12 | pxr
import time:         3 |          3 | numpy.ma
"""


def test_importtime_reports_are_read_with_who_imported_what():
    modules = {m["module"]: m for m in bench_startup.parse_importtime(REPORT)}
    assert list(modules) == ["site", "numpy._core", "numpy.lib", "numpy", "whitted.core.ir", "pxr.Tf", "pxr", "numpy.ma"]
    assert [modules[m]["level"] for m in ("numpy._core", "numpy.lib", "numpy", "whitted.core.ir")] == [3, 2, 1, 0]
    assert modules["numpy._core"]["parent"] == "numpy.lib" and modules["numpy.lib"]["parent"] == "numpy"
    assert modules["numpy"]["parent"] == "whitted.core.ir" and modules["pxr.Tf"]["parent"] == "pxr"
    assert modules["site"]["parent"] is None and modules["numpy.ma"]["parent"] is None
    assert (modules["numpy.lib"]["self"], modules["numpy.lib"]["cumulative"]) == (30, 70)


def test_a_package_counts_its_outermost_imports_once_and_its_later_lazy_ones():
    times = bench_startup.package_times(bench_startup.parse_importtime(REPORT), ("numpy", "pxr", "colour"))
    assert times == {"numpy": 90 + 3, "pxr": 12, "colour": 0}
