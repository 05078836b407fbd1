"""NumPy's RuntimeWarnings (overflow, division by zero, invalid values) as one whitted warning, not raw lines.

The math of the tracer should never overflow; when a scene drives it there
(extreme but valid values), the user gets one line saying so and how often,
instead of NumPy's warnings with whitted's source lines.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from collections import Counter


@contextlib.contextmanager
def numerical_warnings():
    """Collect the RuntimeWarnings raised meanwhile (text -> count); every other warning is shown as usual."""
    counts: Counter = Counter()
    shown = warnings.showwarning

    def collect(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RuntimeWarning):
            counts[str(message)] += 1
        else:
            shown(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", RuntimeWarning)  # counted each time, not once per source line
        warnings.showwarning = collect
        try:
            yield counts
        finally:
            warnings.showwarning = shown


def report_numerical(counts: Counter) -> None:
    """One ``warning:`` line for the collected RuntimeWarnings, if any."""
    if not counts:
        return
    kinds = ", ".join(f"{text} ({n} times)" if n > 1 else text for text, n in counts.most_common())
    print(f"warning: the arithmetic left the range of floating point ({kinds}); the pixels concerned may be wrong "
          "(look for extreme sizes or distances in the scene)", file=sys.stderr)
