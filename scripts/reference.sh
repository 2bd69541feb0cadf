#!/usr/bin/env bash
# The book's generated reference pages, from a built binary (this script builds nothing):
# docs/src/cli.md (every command's --help: `quadcpg docs cli`) and docs/src/campaign-files.md
# (every campaign-file field with the paper and frontier presets' values and the comments of
# optimizer/src/campaign/presets/*.toml: `quadcpg docs campaign`). cli/tests/docs.rs fails when either page
# is not what the binary prints: rerun this after changing a command's help or a preset.
# Usage: scripts/reference.sh [path/to/quadcpg]   (default target/release/quadcpg, else
# target/debug/quadcpg)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [ $# -ge 1 ]; then
  bin=$(realpath "$1")
else
  bin=$root/target/release/quadcpg
  [ -x "$bin" ] || bin=$root/target/debug/quadcpg
fi
[ -x "$bin" ] || { echo "reference.sh: no quadcpg binary at $bin (cargo build --release -p quadcpg)" >&2; exit 2; }
cd "$root"
mkdir -p docs/src
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
"$bin" docs cli > "$tmp/cli.md"
"$bin" docs campaign > "$tmp/campaign-files.md"
cp "$tmp/cli.md" docs/src/cli.md
cp "$tmp/campaign-files.md" docs/src/campaign-files.md
echo "reference.sh: wrote docs/src/cli.md and docs/src/campaign-files.md with $bin"
