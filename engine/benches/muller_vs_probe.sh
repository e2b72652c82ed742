#!/usr/bin/env bash
# Side-by-side timing of the `muller2003` step and the reference probe at the same particle
# and neighbour counts, alternating in one run (figures: docs/benchmarks.md).
# Usage: engine/benches/muller_vs_probe.sh PROBE_DIR [ROUNDS] [SIZES]
#   PROBE_DIR  the probe's Cargo project (built here into target/sphprobe)
#   ROUNDS     alternating rounds; medians are printed (default 5)
#   SIZES      comma list of 100k and 1M (default 100k)
# The script runs from engine/: give relative paths from there, or absolute ones.
set -euo pipefail
cd "$(dirname "$0")/.."
probe_dir="${1:?usage: muller_vs_probe.sh PROBE_DIR [ROUNDS] [SIZES]}"
target="${CARGO_TARGET_DIR:-../target}"
cargo build --release --quiet --manifest-path "$probe_dir/Cargo.toml" --target-dir "$target/sphprobe"
cargo run --release --quiet --example muller_vs_probe -- "$target/sphprobe/release/sphprobe" "${2:-5}" "${3:-100k}"
