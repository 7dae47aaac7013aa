#!/usr/bin/env bash
# Installs the npm tools the tests use to check AVE's outputs — the Khronos glTF validator and the
# MCAP reference reader (@mcap/core) — from the lock files under tools/. Idempotent; skipped with a
# message when npm is unavailable.
set -euo pipefail
cd "$(dirname "$0")"
for dir in gltf-validator mcap-validate; do
  [ -f "$dir/package-lock.json" ] || continue
  if ! command -v npm >/dev/null 2>&1; then
    echo "setup: npm not found; tests that need $dir will be skipped"
    continue
  fi
  if [ ! -d "$dir/node_modules" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules" ]; then
    npm ci --prefix "$dir" --no-audit --no-fund --loglevel=error
  fi
done
