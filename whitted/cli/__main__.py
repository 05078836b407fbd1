"""``python -m whitted.cli``: the same as the ``whitted`` command."""

import sys

from whitted.cli import main

sys.exit(main())
