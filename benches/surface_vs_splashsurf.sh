#!/usr/bin/env bash
# Side-by-side timing of toonwater's surface extraction and splashsurf 0.14.1 on the same
# 100k particles and cube size. Install splashsurf outside the repo first:
#   cargo install splashsurf --version 0.14.1 --root /work/tools
# Usage: benches/surface_vs_splashsurf.sh [SPLASHSURF] [OUT_DIR] [RUNS]
set -euo pipefail
splashsurf="${1:-/work/tools/bin/splashsurf}"
out="${2:-target/surface-vs-splashsurf}"
runs="${3:-5}"
cargo run --release --quiet --example surface_vs_splashsurf -- "$splashsurf" "$out" "$runs"
