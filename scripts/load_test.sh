#!/usr/bin/env bash
# Load test of a local dancegraph server (loopback only, bounded in time), on a
# database holding past results of a given size, while workers generate:
#  1. builds the database: one real job, then its rows copied until the stored
#     uploads and results reach SIZE_MB (default 1100 MB);
#  2. restarts the server on it with WORKERS (2) workers kept busy by real jobs;
#  3. wrk, CONNECTIONS (64) connections for DURATION (10s) each: GET /healthz
#     (the baseline: no database), GET /jobs/{id} of a finished job, GET /jobs;
#  4. DELETE of a running job: how long the answer took, and how long until the
#     worker started the next job.
# Needs wrk and sqlite3 (apt-get install wrk sqlite3) and a release build.
# Environment: BIN (target/release/dancegraph), SIZE_MB, WORKERS, CONNECTIONS,
# DURATION, PORT (18080), KEEP_DB (a path: keep the built database there),
# REUSE_DB (a database kept by KEEP_DB: measure on a copy of it, skip step 1).
set -euo pipefail
cd "$(dirname "$0")/.."

BIN=${BIN:-target/release/dancegraph}
SIZE_MB=${SIZE_MB:-1100}
WORKERS=${WORKERS:-2}
CONNECTIONS=${CONNECTIONS:-64}
DURATION=${DURATION:-10s}
PORT=${PORT:-18080}
MUSIC=tests/fixtures/race1-jt_0-30s.ogg
BASE="http://127.0.0.1:$PORT"

for tool in wrk sqlite3 curl python3; do
  command -v $tool >/dev/null || { echo "$tool is not installed" >&2; exit 1; }
done
[ -x "$BIN" ] || { echo "no binary at $BIN (cargo build --release)" >&2; exit 1; }

TMP=$(mktemp -d)
DB="$TMP/load.db"
SERVER_PID=
stop_server() {
  if [ -n "$SERVER_PID" ] && kill -0 "$SERVER_PID" 2>/dev/null; then
    kill -TERM "$SERVER_PID"
    wait "$SERVER_PID" 2>/dev/null || true
  fi
  SERVER_PID=
}
cleanup() {
  stop_server
  if [ -n "${KEEP_DB:-}" ] && [ -f "$DB" ]; then mv "$DB" "$KEEP_DB"; fi
  rm -rf "$TMP"
}
trap cleanup EXIT

start_server() {
  "$BIN" serve --bind "127.0.0.1:$PORT" --database "sqlite://$DB" \
    --workers "$1" --queue 100000 >>"$TMP/server.log" 2>&1 &
  SERVER_PID=$!
  for _ in $(seq 1 1200); do
    curl -fsS "$BASE/healthz" >/dev/null 2>&1 && return 0
    kill -0 "$SERVER_PID" 2>/dev/null || { cat "$TMP/server.log" >&2; exit 1; }
    sleep 0.1
  done
  echo "server did not start" >&2; exit 1
}
submit() { # body-file content-type query -> job id
  curl -fsS -H "Content-Type: $2" --data-binary "@$1" "$BASE/generate$3" |
    sed -n 's/.*"job_id":"\([^"]*\)".*/\1/p'
}
wait_state() { # id state
  for _ in $(seq 1 6000); do
    curl -fsS "$BASE/jobs/$1" | grep -q "\"state\":\"$2\"" && return 0
    sleep 0.05
  done
  echo "job $1 never $2" >&2; exit 1
}
stored_mb() {
  sqlite3 "$DB" "SELECT (COALESCE((SELECT SUM(length(bytes)) FROM job_inputs), 0)
                       + COALESCE((SELECT SUM(length(bytes)) FROM job_output_chunks), 0)) / 1048576"
}

if [ -n "${REUSE_DB:-}" ]; then
  echo "== reusing $REUSE_DB"
  cp "$REUSE_DB" "$DB"
  SEED=$(sqlite3 "$DB" "SELECT id FROM jobs WHERE state = 'succeeded'
                        ORDER BY created_at DESC, id LIMIT 1")
  echo "jobs: $(sqlite3 "$DB" 'SELECT COUNT(*) FROM jobs'), stored: $(stored_mb) MB"
else
echo "== building a database with ${SIZE_MB} MB of past uploads and results"
start_server 1
SEED=$(submit "$MUSIC" audio/ogg "?seed=1")
wait_state "$SEED" succeeded
stop_server
per=$(stored_mb)
copies=$(( (SIZE_MB + (per > 0 ? per : 1) - 1) / (per > 0 ? per : 1) ))
# Copies of the finished job: same rows, new ids, older timestamps.
sqlite3 "$DB" <<SQL
CREATE TEMP TABLE copies AS
  WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < (
      SELECT CAST(($SIZE_MB * 1048576.0) / MAX(1, (SELECT SUM(length(bytes)) FROM job_inputs)
          + (SELECT SUM(length(bytes)) FROM job_output_chunks)) AS INTEGER) + 1))
  SELECT i, lower(hex(randomblob(16))) AS id FROM n;
INSERT INTO jobs (id, state, progress, stage, options_json, created_at, updated_at, started_at,
                  finished_at, attempts, request_hash)
  SELECT c.id, j.state, j.progress, j.stage, j.options_json,
         strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-' || c.i || ' minutes'), j.updated_at,
         j.started_at, j.finished_at, j.attempts, j.request_hash
  FROM copies c, jobs j WHERE j.id = '$SEED';
INSERT INTO job_inputs (job_id, content_type, bytes)
  SELECT c.id, i.content_type, i.bytes FROM copies c, job_inputs i WHERE i.job_id = '$SEED';
INSERT INTO job_outputs (job_id, name, media_type, size, chunks)
  SELECT c.id, o.name, o.media_type, o.size, o.chunks FROM copies c, job_outputs o WHERE o.job_id = '$SEED';
INSERT INTO job_output_chunks (job_id, name, seq, bytes)
  SELECT c.id, k.name, k.seq, k.bytes FROM copies c, job_output_chunks k WHERE k.job_id = '$SEED';
SQL
echo "jobs: $(sqlite3 "$DB" 'SELECT COUNT(*) FROM jobs'), stored: $(stored_mb) MB," \
     "file: $(( $(stat -c %s "$DB") / 1048576 )) MB (one job: ${per} MB, about ${copies} copies)"
fi

echo "== serving it with $WORKERS workers generating"
start_server "$WORKERS"
for seed in $(seq 2 60); do submit "$MUSIC" audio/ogg "?seed=$seed&strategy=random" >/dev/null; done
sleep 1
echo "running: $(curl -fsS "$BASE/jobs?state=running&limit=1" | sed -n 's/.*"total":\([0-9]*\).*/\1/p')"

measure() { # label path
  echo "-- $1: wrk -c$CONNECTIONS -d$DURATION $2"
  wrk -t2 -c"$CONNECTIONS" -d"$DURATION" --latency "$BASE$2" | tee "$TMP/wrk.txt" |
    grep -E "Requests/sec|^ +(50|90|99)%|Non-2xx|Socket errors"
}
measure "baseline, no database" /healthz
measure "status of a finished job" "/jobs/$SEED"
measure "list, newest 20" "/jobs?limit=20"

echo "== cancelling a running job"
python3 - "$TMP/long.wav" <<'PY'
import math, struct, sys, wave
rate, secs, bpm = 22050, 600, 118
period = int(rate * 60 / bpm)
with wave.open(sys.argv[1], "wb") as w:
    w.setnchannels(1); w.setsampwidth(2); w.setframerate(rate)
    frames = bytearray()
    for i in range(rate * secs):
        p = i % period
        v = 1500 * math.sin(2 * math.pi * 220 * i / rate)
        if p < 400:
            v += 20000 * math.sin(p * 0.9) * (1 - p / 400)
        frames += struct.pack("<h", max(-32768, min(32767, int(v))))
    w.writeframes(bytes(frames))
PY
stop_server
start_server 1
A=$(submit "$TMP/long.wav" audio/wav "")
B=$(submit "$MUSIC" audio/ogg "?seed=99")
for stage in "analysing music" matching synthesising; do
  until curl -fsS "$BASE/jobs/$A" | grep -q "\"stage\":\"$stage\""; do
    curl -fsS "$BASE/jobs/$A" | grep -q '"state":"running"' || break
    sleep 0.01
  done
  t=$(curl -s -o /dev/null -w '%{time_total}' -X DELETE "$BASE/jobs/$A")
  echo "DELETE during \"$stage\": answered in ${t} s"
  wait_state "$B" running
  sqlite3 "$DB" "SELECT 'worker free after ' ||
     printf('%.3f', (julianday(b.started_at) - julianday(a.finished_at)) * 86400) || ' s'
     FROM jobs a, jobs b WHERE a.id = '$A' AND b.id = '$B'"
  wait_state "$B" succeeded
  A=$(submit "$TMP/long.wav" audio/wav "?seed=$RANDOM")
  B=$(submit "$MUSIC" audio/ogg "?seed=$RANDOM")
  wait_state "$A" running
done

echo "== server"
grep -E 'VmHWM|VmRSS' "/proc/$SERVER_PID/status"
