#!/usr/bin/env bash
# Behaviour preserved, byte for byte: runs a fixed set of commands with one `pingpong` binary
# and writes every output file into DIR; two such folders, from two commits, are compared
# with `compare`. A refactor must leave them identical.
#
#   tests/behaviour.sh record DIR [PINGPONG]   # PINGPONG defaults to target/release/pingpong
#   tests/behaviour.sh compare OLD_DIR NEW_DIR # exit 0 when every file is identical
#
# To check a change against the commit before it:
#   git worktree add /tmp/before <commit> && (cd /tmp/before && cargo build --release)
#   tests/behaviour.sh record /tmp/old /tmp/before/target/release/pingpong
#   cargo build --release && tests/behaviour.sh record /tmp/new
#   tests/behaviour.sh compare /tmp/old /tmp/new
#
# Wall times and progress go to stderr, which is not compared; the `measured` latency model
# (the only one that reads the wall clock) is never used here.
set -euo pipefail

usage() {
    sed -n '5,6p' "$0" >&2
    exit 2
}

record() {
    local out=$1 bin=$2
    [ -x "$bin" ] || { echo "behaviour.sh: no pingpong binary at $bin (cargo build --release)" >&2; exit 2; }
    [ -e "$out" ] && { echo "behaviour.sh: $out exists: give a new folder" >&2; exit 2; }
    mkdir -p "$out"
    local run=("$bin")
    step() { echo "behaviour.sh: $*" >&2; }
    step "batch events";  "${run[@]}" batch --trials 100 --seed 1 --out "$out/batch-events" > "$out/batch-events.stdout"
    step "batch oracle";  "${run[@]}" batch --trials 100 --seed 1 --perception oracle --out "$out/batch-oracle" > "$out/batch-oracle.stdout"
    step "batch ideal";   "${run[@]}" batch --trials 50 --set 'camera.distortion=[0, 0, 0, 0]' --out "$out/batch-ideal" > "$out/batch-ideal.stdout"
    step "batch ball";    "${run[@]}" batch --trials 30 --config "$(dirname "$0")/../experiments/configs/ball-scene.toml" --out "$out/batch-ball" > "$out/batch-ball.stdout"
    step "batch fast";    "${run[@]}" batch --trials 50 --set 'camera.sensor.pixel_model="fast"' --out "$out/batch-fast" > "$out/batch-fast.stdout"
    step "export imx636 fast"
    "${run[@]}" export --sequences 1 --camera imx636 --scene full --set 'camera.sensor.pixel_model="fast"' \
        --out "$out/export-imx636-fast" > "$out/export-imx636-fast.stdout"
    step "reproduce";     "${run[@]}" reproduce --batches 2 --out "$out/reproduce" > "$out/reproduce.stdout"
    step "export";        "${run[@]}" export --sequences 4 --scene full --stereo --out "$out/export" > "$out/export.stdout"
    # the stereo export's split lists both cameras' sequences (<seq>_left, <seq>_right)
    local ds="$out/export"
    for tracker in centroid circle-fit motion-centroid; do
        step "stare $tracker"
        "${run[@]}" stare --dataset "$ds" --tracker "$tracker" --window-ms 10 --latency fixed:10 \
            --out "$out/stare-$tracker" > "$out/stare-$tracker.stdout"
    done
    step "stare self-filtered"
    "${run[@]}" stare --dataset "$ds" --tracker centroid --window-ms 10 --latency fixed:10 --self-filter \
        --out "$out/stare-self-filter" > "$out/stare-self-filter.stdout"
    # the PNG is a rasterisation of the SVG (by resvg, with the system's fonts): compared as
    # its SVG, so that the check does not depend on the fonts installed
    find "$out" -name '*.png' -delete
    step "recorded in $out"
}

compare() {
    local old=$1 new=$2
    if diff -r "$old" "$new" > /dev/null; then
        echo "identical: $(find "$old" -type f | wc -l) files"
    else
        diff -rq "$old" "$new" || true
        exit 1
    fi
}

case "${1:-}" in
    record) [ $# -ge 2 ] || usage; record "$2" "${3:-$(dirname "$0")/../target/release/pingpong}" ;;
    compare) [ $# -eq 3 ] || usage; compare "$2" "$3" ;;
    *) usage ;;
esac
