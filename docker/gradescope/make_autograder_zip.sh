#!/usr/bin/env bash
# Builds the zip an instructor uploads to Gradescope ("Configure Autograder"):
#
#   docker/gradescope/make_autograder_zip.sh ASSIGNMENT OUT.zip
#
# ASSIGNMENT is the folder holding assignment.toml (and the reference shaders it names), or
# the .toml file itself.  The zip holds, at its root, what Gradescope looks for:
#   setup.sh, run_autograder       this folder's
#   assignment/                    the assignment's folder (assignment/assignment.toml)
#   shadeplay/                     the grader: server/, shaders/, requirements/runtime.txt,
#                                  pyproject.toml, scripts/install-system-deps.sh
# Run it from anywhere in this checkout; it needs bash, and zip or python3.
set -euo pipefail

usage() { echo "usage: $0 ASSIGNMENT_DIR_OR_TOML OUT.zip" >&2; exit 2; }
[ $# -eq 2 ] || usage
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
out=$2
case "$out" in *.zip) ;; *) echo "$0: OUT must end in .zip: $out" >&2; exit 2 ;; esac

if [ -d "$1" ]; then
    adir=$(cd "$1" && pwd)
    atoml=$adir/assignment.toml
    if [ ! -f "$atoml" ]; then
        echo "$0: $1 has no assignment.toml (give the .toml file itself if it is named otherwise)" >&2
        exit 2
    fi
elif [ -f "$1" ]; then
    adir=$(cd "$(dirname "$1")" && pwd)
    atoml=$adir/$(basename "$1")
else
    echo "$0: no such folder or file: $1" >&2
    exit 2
fi

stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT

# The grader's own files, and nothing of the checkout's state (no bytecode, no venv).
mkdir -p "$stage/shadeplay/requirements" "$stage/shadeplay/scripts"
cp -R "$repo/server" "$repo/shaders" "$stage/shadeplay/"
cp "$repo/requirements/runtime.txt" "$stage/shadeplay/requirements/"
cp "$repo/pyproject.toml" "$stage/shadeplay/"
cp "$repo/scripts/install-system-deps.sh" "$stage/shadeplay/scripts/"
# The web app mounts these two folders (the playground, the interface's examples) and
# refuses to start without them; the grader serves neither, so they go in empty.
mkdir -p "$stage/shadeplay/static" "$stage/shadeplay/docs/examples"

# The instructor's folder, as it is (hidden files left out); its file as assignment.toml.
mkdir -p "$stage/assignment"
cp -R "$adir/." "$stage/assignment/"
find "$stage/assignment" -mindepth 1 -name '.*' -prune -exec rm -rf {} +
if [ "$(basename "$atoml")" != assignment.toml ]; then
    if [ -e "$stage/assignment/assignment.toml" ]; then
        echo "$0: $adir holds both $(basename "$atoml") and assignment.toml: give a folder with one assignment" >&2
        exit 2
    fi
    mv "$stage/assignment/$(basename "$atoml")" "$stage/assignment/assignment.toml"
fi

cp "$here/setup.sh" "$here/run_autograder" "$stage/"
chmod 755 "$stage/setup.sh" "$stage/run_autograder"
find "$stage" \( -name __pycache__ -o -name '*.pyc' \) -prune -exec rm -rf {} +

# Check the assignment file with the grader itself, where this checkout can run it
# (`make setup`'s .venv): a mistake shows here, not on Gradescope's first submission.
check=${SHADEPLAY_PYTHON:-$repo/.venv/bin/python}
if [ -x "$check" ]; then
    PYTHONDONTWRITEBYTECODE=1 PYTHONPATH=$stage/shadeplay "$check" -c '
import sys
from server.errors import ShadeplayError
from server.grader.assignment import load
try:
    a = load(sys.argv[1])
except ShadeplayError as exc:
    sys.exit(f"make_autograder_zip.sh: the assignment file is not right: {exc.message}")
print(f"{a.title!r}: {len(a.scenes)} scenes, {a.max_points:g} points")' "$stage/assignment/assignment.toml"
else
    echo "note: no $check to check the assignment file with (make setup makes one); not checked" >&2
fi

mkdir -p "$(dirname "$out")"
out=$(cd "$(dirname "$out")" && pwd)/$(basename "$out")
rm -f "$out"
if command -v zip >/dev/null 2>&1; then
    (cd "$stage" && zip -q -r -X "$out" .)
else
    (cd "$stage" && python3 -m zipfile -c "$out" ./*)
fi
echo "wrote $out: upload it on the assignment's Configure Autograder page (docker/gradescope/README.md)"
