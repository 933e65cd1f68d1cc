#!/usr/bin/env bash
# `scripts/fuzz.sh SECONDS [TARGET…]`: runs every fuzz target (each pose format, format
# detection, ground truth, sessions), or the ones named, for SECONDS each (default 300), two at
# a time, from the committed seeds
# (fuzz/seeds/<target>) into a growing corpus (fuzz/corpus/<target>). Crashes land in
# fuzz/artifacts/<target>/; copy each into tests/fixtures/fuzz/ so that tests/fuzz_regressions.rs
# replays it. Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
set -euo pipefail
seconds="${1:-300}"
cd "$(dirname "$0")/../fuzz"
targets=(tum csv table matrix opencv moveit easy_handeye visp detect truth session numbers)
shift || true
if (($# > 0)); then targets=("$@"); fi
cargo +nightly fuzz build
run() {
    local target="$1"
    mkdir -p "corpus/$target"
    cargo +nightly fuzz run "$target" "corpus/$target" "seeds/$target" -- \
        -max_total_time="$seconds" -max_len=16384 -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 > "fuzz-$target.log" 2>&1 || echo "$target: FINDING (see fuzz/fuzz-$target.log)"
    echo "$target: $(grep -E 'stat::number_of_executed_units' "fuzz-$target.log" | tail -1)"
}
for ((k = 0; k < ${#targets[@]}; k += 2)); do
    run "${targets[k]}" &
    if ((k + 1 < ${#targets[@]})); then run "${targets[k + 1]}" & fi
    wait
done
