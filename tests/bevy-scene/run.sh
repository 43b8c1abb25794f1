#!/bin/sh
# Every Bevy scene of a cases folder (tests/engines/CASES.md) loaded with Bevy's own world
# deserializer and compared with its `.scn.json`:   tests/bevy-scene/run.sh CASES_DIR
# Builds this standalone crate (Bevy 0.19.1, pinned in Cargo.lock) into target/bevy-scene.
set -eu
case $0 in */*) here=${0%/*} ;; *) here=. ;; esac
here=$(cd "$here" && pwd)
root=$(cd "$here/../.." && pwd)
if [ $# -ne 1 ]; then
    echo "usage: $0 CASES_DIR" >&2
    exit 2
fi
export CARGO_TARGET_DIR="$root/target/bevy-scene"
(cd "$here" && cargo build --locked -q)
check="$CARGO_TARGET_DIR/debug/bevy-scene-check"
n=0
failed=0
for scene in "$1"/*.scn.ron; do
    n=$((n + 1))
    if ! "$check" "$scene" "${scene%.ron}.json" >/dev/null; then
        echo "bevy: $scene failed" >&2
        failed=$((failed + 1))
    fi
done
if [ "$n" -eq 0 ]; then
    echo "bevy: no scenes in $1" >&2
    exit 1
fi
echo "bevy: $n scenes loaded by bevy_world_serialization 0.19.1, $failed failed"
[ "$failed" -eq 0 ]
