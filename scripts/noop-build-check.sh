#!/usr/bin/env bash
# A build with nothing to do compiles nothing (issue 21): runs each build command twice and fails
# if the second prints "Compiling", first on this clone as it is, then with .git/packed-refs moved
# away (a clone need not have it; cargo counts a missing watched file as changed), and put back
# at the end. A clone without packed-refs is checked as it is, then with its refs packed. Usage: scripts/noop-build-check.sh [CARGO_BUILD_ARGS...]; with no
# arguments it checks `cargo build --release -p quadcpg` and `cargo test --workspace --no-run`.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ $# -gt 0 ]; then
  commands=("$*")
else
  commands=("build --release -p quadcpg" "test --workspace --no-run")
fi

git_dir=$(git rev-parse --absolute-git-dir)
common=$(cd "$(git rev-parse --git-common-dir)" && pwd)
packed="$common/packed-refs"
aside="$common/packed-refs.noop-check"

restore() {
  if [ -f "$aside" ]; then mv "$aside" "$packed"; fi
}
trap restore EXIT

check() {
  local label=$1
  for cmd in "${commands[@]}"; do
    local start end out
    start=$(date +%s%N)
    # shellcheck disable=SC2086
    cargo $cmd >/dev/null 2>&1 || { echo "noop-build-check: 'cargo $cmd' failed" >&2; cargo $cmd; exit 1; }
    end=$(date +%s%N)
    printf 'noop-build-check (%s): first cargo %s took %d s\n' "$label" "$cmd" $(((end - start) / 1000000000))
    start=$(date +%s%N)
    # shellcheck disable=SC2086
    out=$(cargo $cmd 2>&1)
    end=$(date +%s%N)
    if grep -qE '^ *Compiling ' <<<"$out"; then
      echo "noop-build-check: FAILED ($label): a second 'cargo $cmd' with no change compiled:" >&2
      grep -E '^ *Compiling ' <<<"$out" >&2
      exit 1
    fi
    printf 'noop-build-check (%s): second cargo %s compiled nothing, %d ms\n' \
      "$label" "$cmd" $(((end - start) / 1000000))
  done
}

if [ -f "$packed" ]; then
  check "with packed-refs"
  # Move the branch HEAD names out of packed-refs into its loose file, as a clone without
  # packed-refs has it, then move packed-refs away.
  if ref=$(git symbolic-ref -q HEAD) && [ ! -f "$common/$ref" ]; then
    mkdir -p "$(dirname "$common/$ref")"
    git rev-parse HEAD >"$common/$ref"
  fi
  mv "$packed" "$aside"
  check "without packed-refs"
else
  check "without packed-refs"
  # Then as after a `git gc`: the refs packed.
  git pack-refs --all
  check "with packed-refs"
fi
