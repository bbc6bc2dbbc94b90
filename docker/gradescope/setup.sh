#!/usr/bin/env bash
# Gradescope runs this once, as root with the network on, when it builds the autograder's
# image from the zip (unpacked in /autograder/source): it installs what the grader needs,
# so that run_autograder needs nothing from the network.
#
# 1. The GL runtime (Mesa's EGL and llvmpipe), with scripts/install-system-deps.sh, the
#    same script the Dockerfile, `make run` and CI use; its package names are Ubuntu's too.
# 2. A Python 3.11 or later, a final release (tomllib; sys.get_int_max_str_digits, which
#    the service's JSON parser uses, is in 3.11.0 final and not in its release candidates):
#    Ubuntu 24.04's python3 (3.12).  Ubuntu 22.04 has none: its python3 is 3.10, and its
#    python3.11 package is 3.11.0rc1, on which the grader fails; there this stops, saying
#    to choose the Ubuntu 24.04 base image.
# 3. A venv in /autograder/shadeplay-venv with the locked dependencies
#    (requirements/runtime.txt: every version pinned, every file's hash checked, wheels only).
#    The lock is resolved for 3.11, what CI tests; its hashes cover each pinned version's
#    wheels for every Python, so a newer Python gets the same versions.  Should a pin have
#    no wheel for this Python, it falls back to pyproject.toml's ranges, and says so.
# 4. The source compiled to bytecode (each submission's start-up then skips it), and one
#    EGL context made, so that a base image without a working GL fails here, in the build
#    log, and not on the first student's submission.
set -euo pipefail

cd "$(dirname "$0")"
SOURCE=$PWD/shadeplay
VENV=/autograder/shadeplay-venv
export DEBIAN_FRONTEND=noninteractive

apt-get update
sh "$SOURCE/scripts/install-system-deps.sh"

is_new_enough() {
    "$1" -c 'import sys, venv, ensurepip; sys.exit(sys.version_info < (3, 11, 0, "final"))' 2>/dev/null
}

pick_python() {
    for py in python3 python3.14 python3.13 python3.12 python3.11; do
        if command -v "$py" >/dev/null 2>&1 && is_new_enough "$(command -v "$py")"; then
            command -v "$py"
            return 0
        fi
    done
    return 1
}

if ! PYTHON=$(pick_python); then
    echo "setup.sh: the grader needs Python 3.11 or later (a final release); this base image has"
    echo "setup.sh: $(python3 --version 2>&1). Choose the Ubuntu 24.04 base image on Gradescope's"
    echo "setup.sh: Configure Autograder page (docker/gradescope/README.md), and upload the zip again."
    exit 1
fi
echo "setup.sh: using $PYTHON ($("$PYTHON" --version 2>&1))"

"$PYTHON" -m venv "$VENV"
PIP=("$VENV/bin/python" -m pip install --no-cache-dir --disable-pip-version-check)
if ! "${PIP[@]}" --require-hashes --only-binary=:all: --no-deps -r "$SOURCE/requirements/runtime.txt"; then
    echo "setup.sh: the lock does not install on $("$PYTHON" --version 2>&1);"
    echo "setup.sh: installing pyproject.toml's ranges instead (versions CI has not tested)"
    "$VENV/bin/python" -c 'import sys, tomllib
print("\n".join(tomllib.load(open(sys.argv[1], "rb"))["project"]["dependencies"]))' \
        "$SOURCE/pyproject.toml" >/tmp/shadeplay-requirements.txt
    "${PIP[@]}" --only-binary=:all: -r /tmp/shadeplay-requirements.txt
fi
"$VENV/bin/python" -m pip check

"$VENV/bin/python" -m compileall -q "$SOURCE/server"
# The source is the grader's: it runs from there and is not installed.
LP_NUM_THREADS=1 PYTHONPATH=$SOURCE "$VENV/bin/python" -c '
from server.gpu.context import create_context, gl_info
print("setup.sh: GL works:", gl_info(create_context()))'
echo "setup.sh: done"
