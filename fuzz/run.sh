#!/usr/bin/env bash
# Builds every fuzz target on the stable toolchain and runs each one: once over its saved
# crashes (fuzz/regressions/<target>/), then for SECONDS_PER_TARGET (default 30) from its
# seeds (fuzz/corpus/<target>/). Fails if any target crashes, hangs or runs out of memory.
#
#   bash fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]
#
# Stable rustc has no -Zsanitizer, so this is cargo-fuzz's `--sanitizer none` build done by
# hand: LLVM's SanitizerCoverage pass (edge counters, the PC table and comparison tracing
# that libFuzzer's guidance needs) turned on through codegen flags, and libFuzzer itself
# compiled from libfuzzer-sys with the system C++ compiler. Panics, integer overflow and
# debug assertions abort, which libFuzzer reports as crashes.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
seconds="${1:-30}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(aedat4 npy anno config urdf protocol inputs trace)

host="$(rustc -vV | sed -n 's/^host: //p')"
flags="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4"
flags+=" -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table"
flags+=" -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing"
# --target keeps the flags off build scripts and proc macros, which must not be instrumented.
RUSTFLAGS="${RUSTFLAGS:-} $flags" CARGO_TARGET_DIR="$here/target" \
    cargo build --release --manifest-path "$here/Cargo.toml" --target "$host" --bins
bin="$here/target/$host/release"
logs="$here/target/logs"
mkdir -p "$logs"

# libFuzzer options shared by both runs: a unit slower than 10 s counts as a hang; FUZZ_SEED
# fixes the mutation sequence (0, the default, draws one), so a CI failure can be replayed.
common=(-rss_limit_mb=2048 -timeout=10 -print_final_stats=1 -seed="${FUZZ_SEED:-0}")
failed=()
summary=()
for t in "${targets[@]}"; do
    mkdir -p "$here/artifacts/$t" "$here/corpus-work/$t"
    opts=("${common[@]}" -artifact_prefix="$here/artifacts/$t/")
    regressions=("$here/regressions/$t"/*)
    if [ -e "${regressions[0]}" ]; then
        if ! "$bin/$t" "${opts[@]}" "${regressions[@]}" >"$logs/$t.regressions.log" 2>&1; then
            echo "== $t: a saved regression input crashes again:"; tail -n 30 "$logs/$t.regressions.log"
            failed+=("$t (regressions)")
            continue
        fi
        echo "== $t: ${#regressions[@]} regression inputs pass"
    fi
    # New inputs go to corpus-work (kept between runs, not committed); the seeds stay as they are.
    if "$bin/$t" "${opts[@]}" -max_total_time="$seconds" "$here/corpus-work/$t" "$here/corpus/$t" >"$logs/$t.log" 2>&1; then
        status=ok
    else
        status=CRASH
        failed+=("$t")
        echo "== $t crashed:"; tail -n 40 "$logs/$t.log"
    fi
    execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$logs/$t.log")"
    inited="$(grep -m1 -o 'INITED cov: [0-9]*' "$logs/$t.log" | grep -o '[0-9]*$' || true)"
    final="$(grep -o 'cov: [0-9]* ft: [0-9]*' "$logs/$t.log" | tail -n 1)"
    rss="$(sed -n 's/^stat::peak_rss_mb: *//p' "$logs/$t.log")"
    summary+=("$(printf '%-9s %-5s %10s execs  start cov %-6s final %-20s peak %s MB' "$t" "$status" "${execs:-?}" "${inited:-?}" "${final:-?}" "${rss:-?}")")
done

echo "== fuzz summary (${seconds} s a target; logs in $logs)"
printf '%s\n' "${summary[@]}"
if [ ${#failed[@]} -gt 0 ]; then
    echo "== crashed: ${failed[*]} (inputs in $here/artifacts/)"
    exit 1
fi
