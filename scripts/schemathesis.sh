#!/usr/bin/env bash
# Contract fuzzing: schemathesis generates requests from /openapi.yaml of a real
# server and runs all its checks, once anonymously and once with the admin token.
# Loopback only; every run is bounded by --max-examples and a time limit.
#   scripts/schemathesis.sh [BIN]     (default target/debug/dancegraph)
# Environment: SCHEMATHESIS (the CLI, default `schemathesis`), PORT (18090),
# EXAMPLES (per operation, default 40).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/debug/dancegraph}
ST=${SCHEMATHESIS:-schemathesis}
PORT=${PORT:-18090}
EXAMPLES=${EXAMPLES:-40}
TOKEN=contract-test-token
BASE="http://127.0.0.1:$PORT"

TMP=$(mktemp -d)
SERVER_PID=
cleanup() {
  if [ -n "$SERVER_PID" ] && kill -0 "$SERVER_PID" 2>/dev/null; then
    kill -TERM "$SERVER_PID"; wait "$SERVER_PID" 2>/dev/null || true
  fi
  rm -rf "$TMP"
}
trap cleanup EXIT

"$BIN" serve --bind "127.0.0.1:$PORT" --database "sqlite://$TMP/contract.db" \
  --workers 1 --queue 10000 --admin-token "$TOKEN" >"$TMP/server.log" 2>&1 &
SERVER_PID=$!
for _ in $(seq 1 3000); do
  curl -fsS "$BASE/readyz" >/dev/null 2>&1 && break
  kill -0 "$SERVER_PID" 2>/dev/null || { cat "$TMP/server.log" >&2; exit 1; }
  sleep 0.1
done
curl -fsS "$BASE/readyz" >/dev/null

run() {
  timeout 1200 "$ST" --config-file schemathesis.toml run "$BASE/openapi.yaml" \
    --checks all --max-examples "$EXAMPLES" --seed 2009 "$@"
}
echo "== schemathesis, anonymous"
run
echo "== schemathesis, with the admin token"
run -H "Authorization: Bearer $TOKEN"
