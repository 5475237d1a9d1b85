#!/usr/bin/env bash
# Smoke run of the fuzz targets in fuzz/: each target for FUZZ_SECONDS (default 30 s) with
# `cargo +nightly fuzz`, starting from its seeds and past crash inputs. It runs only with
# CDPM_FUZZ_SMOKE=1: building the targets (the whole dependency tree with nightly and the
# address sanitizer) costs far more than the CI's budget. Otherwise, and without a nightly
# toolchain or cargo-fuzz, it prints why and skips (exit 0); the seeds and the regression
# inputs are replayed on stable by crates/cdpm-log/tests/fuzz_replay.rs in every test run.
# A crash, hang (over 10 s for one input) or out-of-memory (over 2 GiB) fails the script;
# libFuzzer writes the input to fuzz/artifacts/<target>/.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

seconds="${FUZZ_SECONDS:-30}"
if [ "${CDPM_FUZZ_SMOKE:-0}" != 1 ]; then
    echo "fuzz smoke: skipped, set CDPM_FUZZ_SMOKE=1 to build and run the targets (the seeds" \
        "and past crash inputs are replayed on stable by the fuzz_replay test)"
    exit 0
fi
if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "fuzz smoke: skipped, no nightly toolchain (rustup toolchain install nightly)"
    exit 0
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    echo "fuzz smoke: skipped, cargo-fuzz is not installed (cargo install cargo-fuzz)"
    exit 0
fi

targets=$(cargo +nightly fuzz list)
start=$(date +%s)
cargo +nightly fuzz build --release $targets >/dev/null
echo "fuzz smoke: targets built in $(($(date +%s) - start)) s"
for t in $targets; do
    # A scratch corpus: what the run finds is not kept (fuzz/seeds stays small).
    work=$(mktemp -d)
    regressions=regressions/$t
    mkdir -p "$regressions"
    echo "fuzz smoke: $t for ${seconds} s"
    status=0
    cargo +nightly fuzz run --release "$t" "$work" "seeds/$t" "$regressions" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        >"$work.log" 2>&1 || status=$?
    grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb)' "$work.log" || true
    if [ "$status" -ne 0 ]; then
        tail -n 40 "$work.log"
        echo "fuzz smoke: $t FAILED (exit $status), input in fuzz/artifacts/$t/"
        rm -rf "$work" "$work.log"
        exit 1
    fi
    rm -rf "$work" "$work.log"
done
echo "fuzz smoke: done in $(($(date +%s) - start)) s"
