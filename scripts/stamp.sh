# Sourced by the scripts that write the book's tables, for the stamp each table carries:
# $rev, the commit (with -dirty when the code differs from it), and $machine, the CPU.
rev=$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- engine kernels optimizer terrains cli || echo "-dirty")
machine="$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
