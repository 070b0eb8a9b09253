#!/usr/bin/env bash
# The performance figures of docs/performance.md on the machine this runs on (meant for a real
# GPU; on lavapipe it works too, slowly): bench-report with the default kernel and with the
# filtered lookups, then bench-error on the curated scenes. Writes everything under OUT (default
# gpu-bench/), refusing to overwrite an existing folder.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-gpu-bench}"
if [ -e "$out" ]; then
    echo "error: $out exists; give another folder or remove it" >&2
    exit 1
fi
mkdir -p "$out"
cargo build --release -p mrpnn-cli
bin=target/release/mrpnn
"$bin" info | tee "$out/info.txt"
# Default kernel (exact lookups, auto precision), then the filtered lookups.
"$bin" bench-report --sizes 256,1024 --runs 5 --out "$out/performance.md"
"$bin" bench-report --sizes 256,1024 --runs 5 --lookups filtered --out "$out/performance-filtered.md"
"$bin" bench-error assets/scenes/*.toml --size 64 --reference-spp 2048 --frames 32 \
    --max-spp 1024 --out "$out/error-vs-time" --report "$out/error-vs-time.md"
tail -n 1 "$out/performance.md" "$out/performance-filtered.md"
