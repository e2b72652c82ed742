#!/usr/bin/env bash
# Same-machine, same-run comparison with SPlisHSPlasH's DFSPH on the anchor dam break
# (docs/benchmarks.md: 31,250 particles of radius 0.01 m, 0.5 x 1 x 0.5 m column, 2 x 2 x
# 0.52 m tank, maxError 0.05 %, 0.5 s). SPlisHSPlasH comes from PyPI (pysplishsplash, its
# own Python bindings), installed into a venv under target/. Not part of CI: a measurement
# (≈ 1.5 min a round on 2 cores), not a test.
# Usage: benches/splishsplash/compare.sh [ROUNDS]   (default 3)
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds="${1:-3}"
venv=target/splishsplash-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet pysplishsplash==2.19.0 numpy
fi
# The wheel bundles its own libGLdispatch; its libGLU asks for the system's libGL.so.1,
# which (where Mesa is installed, e.g. with chromium) loads a second libGLdispatch and the
# import segfaults in __glDispatchInit. Point libGL.so.1 at the bundled libOpenGL instead.
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
shim=target/splishsplash-glshim
mkdir -p "$shim"
ln -sf "$(ls "$site"/pysplishsplash.libs/libOpenGL-*.so*)" "$shim/libGL.so.1"
cargo build --release --quiet
out=target/splishsplash-out
mkdir -p "$out"
# SCHED_FIFO where allowed (root), so the two runs are not delayed by other work alike.
prio=()
if chrt -f 10 true 2>/dev/null; then prio=(chrt -f 10); fi
LD_LIBRARY_PATH="$PWD/$shim" OMP_NUM_THREADS="$(nproc)" "${prio[@]}" \
  "$venv/bin/python" benches/splishsplash/compare.py target/release/toonwater "$rounds" "$out"
