#!/usr/bin/env bash
# Side-by-side timing of toonwater's surface extraction and splashsurf 0.14.1 on the same
# 100k particles and cube size. Install splashsurf first (`cargo install splashsurf
# --version 0.14.1`); it is taken from PATH unless given as the first argument.
# Usage: engine/benches/surface_vs_splashsurf.sh [SPLASHSURF] [OUT_DIR] [RUNS]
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
