#!/bin/sh
# The three.js and Babylon.js engine checks (threejs.mjs, babylon.mjs) on a cases file (CASES.md):
#   tests/engines/run-node.sh CASES_JSON
# Installs the engines pinned in package.json (+ package-lock.json) into target/npm-engines (never
# into the repository) when they are missing or the pins changed, then runs both scripts with
# NODE_PATH set; any failure of either fails (exit 1). Without node/npm, or when the install fails
# (no network), it prints a notice and passes (exit 0), except under CI=true, where that fails.
set -u
case $0 in */*) here=${0%/*} ;; *) here=. ;; esac
here=$(cd "$here" && pwd)
root=$(cd "$here/../.." && pwd)
prefix="$root/target/npm-engines"
if [ $# -ne 1 ]; then
    echo "usage: $0 CASES_JSON" >&2
    exit 2
fi
skip() {
    if [ "${CI:-}" = true ]; then
        echo "run-node.sh: $1; required when CI=true" >&2
        exit 1
    fi
    echo "run-node.sh: $1: three.js/Babylon.js engine checks skipped" >&2
    exit 0
}
command -v node >/dev/null 2>&1 || skip "node not found"
command -v npm >/dev/null 2>&1 || skip "npm not found"

installed() {
    cmp -s "$here/package.json" "$prefix/package.json" &&
        cmp -s "$here/package-lock.json" "$prefix/package-lock.json" &&
        [ -f "$prefix/node_modules/three/package.json" ] &&
        [ -f "$prefix/node_modules/@babylonjs/core/package.json" ] &&
        [ -f "$prefix/node_modules/@babylonjs/loaders/package.json" ]
}
if ! installed; then
    echo "run-node.sh: installing the pinned engines into $prefix" >&2
    mkdir -p "$prefix" || exit 1
    cp "$here/package.json" "$here/package-lock.json" "$prefix/" || exit 1
    # npm ci: exactly the lock file's versions and integrity hashes.
    npm ci --no-audit --no-fund --prefix "$prefix" >&2 || {
        rm -f "$prefix/package.json"   # so the next run tries again
        skip "npm ci into $prefix failed (no network?)"
    }
fi

status=0
NODE_PATH="$prefix/node_modules" node "$here/threejs.mjs" "$1" || status=1
NODE_PATH="$prefix/node_modules" node "$here/babylon.mjs" "$1" || status=1
exit $status
