"""Regenerate the column table of docs/ir.md from the IR declarations in whitted/core/ir/ (tables.py).

    python tools/ir_doc.py            # rewrite docs/ir.md between its marker comments
    python tools/ir_doc.py --check    # exit 1 if docs/ir.md differs from the declarations

Only the block between the markers is generated; the rest of the page is prose
written by hand. tests/test_ir.py fails when the block is out of date.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from whitted.core.ir import splice_columns_doc

DEFAULT_DOC = Path(__file__).resolve().parent.parent / "docs" / "ir.md"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("doc", nargs="?", type=Path, default=DEFAULT_DOC, help="the Markdown file (default: docs/ir.md)")
    parser.add_argument("--check", action="store_true", help="only report whether the file is up to date")
    args = parser.parse_args(argv)
    text = args.doc.read_text(encoding="utf-8")
    try:
        generated = splice_columns_doc(text)
    except ValueError as exc:
        print(f"{args.doc}: {exc}", file=sys.stderr)
        return 2
    if generated == text:
        print(f"{args.doc}: up to date")
        return 0
    if args.check:
        print(f"{args.doc}: the column table differs from the declarations in whitted/core/ir/; run python tools/ir_doc.py", file=sys.stderr)
        return 1
    args.doc.write_text(generated, encoding="utf-8")
    print(f"{args.doc}: column table regenerated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
