#!/bin/sh
# The Unity + Unreal engine check (unity_unreal.py) on a cases file (CASES.md):
#   tests/engines/run-python.sh CASES_JSON
# Needs python3 and PyYAML. Without them it prints a notice and passes (exit 0), except under
# CI=true, where a missing PyYAML (or a missing python3, which implies it) fails (exit 1).
set -u
case $0 in */*) here=${0%/*} ;; *) here=. ;; esac
if [ $# -ne 1 ]; then
    echo "usage: $0 CASES_JSON" >&2
    exit 2
fi
skip() {
    if [ "${CI:-}" = true ]; then
        echo "run-python.sh: $1; required when CI=true" >&2
        exit 1
    fi
    echo "run-python.sh: $1: Unity/Unreal engine check skipped" >&2
    exit 0
}
command -v python3 >/dev/null 2>&1 || skip "python3 not found"
python3 -c 'import yaml' >/dev/null 2>&1 ||
    skip "PyYAML not installed for $(command -v python3) (pip install pyyaml)"
exec python3 "$here/unity_unreal.py" "$1"
