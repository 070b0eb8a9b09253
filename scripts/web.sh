#!/usr/bin/env bash
# The viewer as a static site (MRPNN on WebGPU, crates/web).
#   scripts/web.sh build        writes target/web/ (index.html at its root; nothing is fetched
#                               from outside that folder: the weights and the default cloud are
#                               in the wasm module)
#   scripts/web.sh serve [PORT] serves target/web/ on http://127.0.0.1:PORT (default 8080)
# Needs the wasm32-unknown-unknown target (rustup) and wasm-bindgen's command-line tool at the
# version Cargo.lock pins, both installed here when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/web
case "${1:-build}" in
  build)
    version=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
    rustup target list --installed | grep -qx wasm32-unknown-unknown ||
      rustup target add wasm32-unknown-unknown
    if ! wasm-bindgen --version 2>/dev/null | grep -qF " $version"; then
      echo "installing wasm-bindgen-cli $version"
      cargo install wasm-bindgen-cli --version "$version"
    fi
    cargo build --release --locked --target wasm32-unknown-unknown -p mrpnn-web
    wasm="${CARGO_TARGET_DIR:-target}/wasm32-unknown-unknown/release/mrpnn_web.wasm"
    rm -rf "$out.partial"
    mkdir -p "$out.partial"
    wasm-bindgen --target web --no-typescript --out-dir "$out.partial" "$wasm"
    cp crates/web/index.html crates/web/check.html "$out.partial/"
    rm -rf "$out"
    mv "$out.partial" "$out"
    echo "wrote $out/ ($(du -sh "$out" | cut -f1); the module $(du -h "$out/mrpnn_web_bg.wasm" | cut -f1))"
    ;;
  serve)
    [ -f "$out/index.html" ] || { echo "no $out/index.html: run scripts/web.sh build first" >&2; exit 1; }
    echo "serving $out/ on http://127.0.0.1:${2:-8080}/"
    exec python3 -m http.server "${2:-8080}" --bind 127.0.0.1 --directory "$out"
    ;;
  *)
    echo "usage: scripts/web.sh build | serve [PORT]" >&2
    exit 2
    ;;
esac
