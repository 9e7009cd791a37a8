#!/usr/bin/env bash
# Coverage-guided fuzzing of the three input boundaries with libFuzzer, outside CI.
#   fuzz/run.sh [RUNS]        every target, RUNS executions each (default 1000000)
#   TARGETS="bvh_text" fuzz/run.sh 200000
# The flags are the ones cargo-fuzz passes for `--sanitizer none`; they are
# stable rustc options, so plain cargo builds the targets (no cargo-fuzz needed).
# Corpora grow under fuzz/corpus/<target> (seeded from fuzz/seeds and the test
# fixtures); crashes land in fuzz/artifacts/<target>.
set -euo pipefail
cd "$(dirname "$0")"
RUNS=${1:-1000000}
TARGETS=${TARGETS:-"bvh_text audio_bytes multipart"}
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
 -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
 -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
cargo build --release --target x86_64-unknown-linux-gnu --bins
BIN=target/x86_64-unknown-linux-gnu/release
seed() {
  local target=$1 dir=corpus/$1
  mkdir -p "$dir" "artifacts/$target"
  case $target in
    bvh_text) cp -n seeds/*.bvh "$dir"/ 2>/dev/null || true
              cp -n ../tests/fixtures/motion/*.bvh.gz "$dir"/ 2>/dev/null || true ;;
    audio_bytes) for f in ../tests/fixtures/music/race1_2s_*.wav ../tests/fixtures/music/race1_2s_alac.m4a; do
                   head -c 65536 "$f" > "$dir/$(basename "$f")"; done ;;
    multipart) cp -n seeds/*.multipart "$dir"/ 2>/dev/null || true ;;
  esac
}
for t in $TARGETS; do
  seed "$t"
  echo "== $t: $RUNS runs"
  "$BIN/$t" -runs="$RUNS" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="artifacts/$t/" -print_final_stats=1 "corpus/$t" 2>&1 | tail -25
  echo "corpus/$t: $(ls "corpus/$t" | wc -l) files, $(du -sk "corpus/$t" | cut -f1) KiB"
done
