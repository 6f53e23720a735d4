#!/usr/bin/env bash
# Installs the Node.js MCAP reader of the bag tests (tools/mcap_js: @mcap/core, @mcap/nodejs,
# @mcap/support at the exact versions of its package-lock.json) with `npm ci`.
#
# Idempotent: skipped when node_modules matches the lock file (a stamp holds its hash).
# Optional: without node and npm on PATH it says so and exits 0 (the reader tests then skip).
# Environment: VSWT_SKIP_NODE_READER=1 skips it.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DIR="$ROOT/tools/mcap_js"
say() { echo "[setup] $*"; }

if [ "${VSWT_SKIP_NODE_READER:-0}" = 1 ]; then
  say "Node.js MCAP reader skipped (VSWT_SKIP_NODE_READER=1)"
  exit 0
fi
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  say "node/npm not found: Node.js MCAP reader not installed (its tests will skip); fix: apt-get install nodejs npm"
  exit 0
fi

lock_hash="$( (cat "$DIR/package.json" "$DIR/package-lock.json"; node --version) | sha256sum | cut -d' ' -f1)"
stamp="$DIR/node_modules/.vswt-stamp"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$lock_hash" ] \
   && [ -d "$DIR/node_modules/@mcap/core" ] && [ -d "$DIR/node_modules/@mcap/nodejs" ] \
   && [ -d "$DIR/node_modules/@mcap/support" ]; then
  say "Node.js MCAP reader up to date"
  exit 0
fi

say "installing the Node.js MCAP reader (npm ci in tools/mcap_js)"
log="$ROOT/build/logs/npm-mcap-js.log"
mkdir -p "$(dirname "$log")"
# --ignore-scripts: the reader needs no install scripts (protobufjs' is a version notice).
if ! (cd "$DIR" && npm ci --ignore-scripts --no-audit --no-fund) >"$log" 2>&1; then
  tail -n 20 "$log" >&2
  echo "[setup] error: npm ci in tools/mcap_js failed (full log: ${log#"$ROOT"/})" >&2
  exit 1
fi
printf '%s\n' "$lock_hash" >"$stamp"
say "Node.js MCAP reader installed"
