#!/bin/sh
# Refreshes the hash-pinned lock files from pyproject.toml's ranges:
#   requirements/runtime.txt  the service's dependencies (docker/Dockerfile installs these)
#   requirements/test.txt     the same plus the test extras (make run, make test and so CI)
#   requirements/bench.txt    the test lock's versions plus the bench extra (make bench)
# Both pin every package, transitive ones included, to one version with the sha256 of each
# of its files on the index, and are installed with pip's --require-hashes.
#
#   scripts/lock.sh                          add what pyproject.toml gained, keep every other pin
#   scripts/lock.sh --upgrade                every package to the newest its range allows
#   scripts/lock.sh --upgrade-package rq     one package (and what it needs)
#
# Then `make test` (the Makefile reinstalls when a lock changes), commit the locks, and raise
# the floors in pyproject.toml to what was tested.  The resolver is uv, pinned here and
# installed into build/lock-tools from PyPI; CI and the image need only pip.
set -eu
cd "$(dirname "$0")/.."
UV_VERSION=0.13.15
tools=build/lock-tools
if ! "$tools/bin/uv" --version 2>/dev/null | grep -q "^uv $UV_VERSION\b"; then
    python3 -m venv "$tools"
    "$tools/bin/python" -m pip install --quiet "uv==$UV_VERSION"
fi
# Python 3.11 on Linux: Debian 12's python3 (the image) and CI's interpreter.
set -- --python-version 3.11 --python-platform x86_64-unknown-linux-gnu --generate-hashes \
    --custom-compile-command "scripts/lock.sh" --quiet "$@"
"$tools/bin/uv" pip compile pyproject.toml -o requirements/runtime.txt "$@"
"$tools/bin/uv" pip compile pyproject.toml --extra test -o requirements/test.txt "$@"
# The benches run in the test venv: the test lock's versions are kept (constraints).
"$tools/bin/uv" pip compile pyproject.toml --extra test --extra bench -c requirements/test.txt -o requirements/bench.txt "$@"
for f in runtime test bench; do echo "requirements/$f.txt: $(grep -c '^[A-Za-z0-9]' requirements/$f.txt) packages"; done
