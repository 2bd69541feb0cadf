#!/usr/bin/env python3
"""Puts a generated block between its markers in the README and the book.

    python3 scripts/splice.py NAME FILE

replaces everything between `<!-- NAME:begin ... -->` and `<!-- NAME:end -->` in README.md and in
every docs/src/**/*.md that holds the markers with FILE's text, so that a figure quoted outside
its generated table still comes from the script that writes it. Fails when no page holds NAME."""
import pathlib
import re
import sys

name, block = sys.argv[1], pathlib.Path(sys.argv[2]).read_text().rstrip("\n")
root = pathlib.Path(__file__).resolve().parent.parent
pages = [root / "README.md", *sorted((root / "docs" / "src").rglob("*.md"))]
pattern = re.compile(rf"(<!-- {re.escape(name)}:begin[^\n]*-->\n).*?(<!-- {re.escape(name)}:end -->)", re.S)
hits = 0
for page in pages:
    text = page.read_text()
    new, n = pattern.subn(lambda m: m.group(1) + block + "\n" + m.group(2), text)
    if n:
        hits += n
        page.write_text(new)
        print(f"spliced {name} into {page.relative_to(root)}", file=sys.stderr)
if not hits:
    sys.exit(f"splice.py: no page holds the markers <!-- {name}:begin --> ... <!-- {name}:end -->")
