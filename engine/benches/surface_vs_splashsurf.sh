#!/usr/bin/env bash
# Side-by-side timing of toonwater's surface extraction and splashsurf 0.14.1 on the same
# 100k particles and cube size, in one run (figures: docs/benchmarks.md).
# Install splashsurf first (`cargo install splashsurf --version 0.14.1`); it is taken from
# PATH unless given as the first argument.
# Usage: engine/benches/surface_vs_splashsurf.sh [SPLASHSURF] [OUT_DIR] [RUNS]
#   SPLASHSURF  the splashsurf binary (default: the one on PATH)
#   OUT_DIR     where the particle and mesh files go (default: target/surface-vs-splashsurf
#               at the workspace root)
#   RUNS        timed runs of each tool; the median is printed (default 5)
# The script runs from engine/: give relative paths from there, or absolute ones.
set -euo pipefail
cd "$(dirname "$0")/.."
splashsurf="${1:-$(command -v splashsurf || true)}"
if [[ -z "$splashsurf" ]]; then
  echo "splashsurf not found on PATH: cargo install splashsurf --version 0.14.1, or pass its path" >&2
  exit 2
fi
out="${2:-../target/surface-vs-splashsurf}"
runs="${3:-5}"
cargo run --release --quiet --example surface_vs_splashsurf -- "$splashsurf" "$out" "$runs"
