"""Regenerate the generated tables of the docs from their declarations in whitted/core/ir/.

    python tools/ir_doc.py            # rewrite each page between its marker comments
    python tools/ir_doc.py --check    # exit 1 if a page differs from the declarations
    python tools/ir_doc.py COPY.md    # a copy of one of the pages (found by its name: ir.md, python-api.md)

docs/ir.md holds the IR's columns (declared in whitted/core/ir/tables.py),
docs/python-api.md the render settings (declared in whitted/core/ir/settings.py).
Only the blocks between the markers are generated; the rest of each page is
prose written by hand. tests/test_ir.py and tests/test_settings.py fail when a
block is out of date.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from whitted.core.ir.doc import GENERATED_DOCS

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pages", nargs="*", type=Path, help="the Markdown files (default: docs/ir.md and docs/python-api.md)")
    parser.add_argument("--check", action="store_true", help="only report whether the pages are up to date")
    args = parser.parse_args(argv)
    by_name = {Path(page).name: splice for page, splice in GENERATED_DOCS.items()}
    pages = args.pages or [ROOT / page for page in GENERATED_DOCS]
    status = 0
    for page in pages:
        splice = by_name.get(page.name)
        if splice is None:
            print(f"{page}: no generated table is known for a page of this name ({', '.join(by_name)})", file=sys.stderr)
            return 2
        path = page
        text = path.read_text(encoding="utf-8")
        try:
            generated = splice(text)
        except ValueError as exc:
            print(f"{page}: {exc}", file=sys.stderr)
            return 2
        if generated == text:
            print(f"{page}: up to date")
        elif args.check:
            print(f"{page}: the generated table differs from the declarations in whitted/core/ir/; run python tools/ir_doc.py",
                  file=sys.stderr)
            status = 1
        else:
            path.write_text(generated, encoding="utf-8")
            print(f"{page}: generated table regenerated")
    return status


if __name__ == "__main__":
    sys.exit(main())
