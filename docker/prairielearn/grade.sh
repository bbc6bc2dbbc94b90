#!/usr/bin/env bash
# PrairieLearn's external grader entrypoint (the image's /usr/local/bin/shadeplay-grade;
# a question's info.json names it as externalGradingOptions.entrypoint).
#
# PrairieLearn mounts the job at /grade: the student's files in /grade/student, the
# question's tests/ folder (the assignment file and its reference shaders) in /grade/tests,
# and expects /grade/results/results.json.  The grader-host reads that file only when this
# script exits 0, so it always does once a results.json is there; when the grader wrote
# none (a bad assignment file, the kernel killing it for memory), this writes one itself
# with printf: "gradable": false, so the student is charged no attempt.
#
# The job folder belongs to root (the grader-host makes it 0700), so the container starts
# as root; the grading itself, which JIT-compiles the student's GLSL on the CPU, runs as
# the unprivileged shadeplay user (uid 10001) on a copy of the inputs.
set -u

GRADE=${PL_GRADE_DIR:-/grade}
RESULTS=$GRADE/results/results.json
PYTHON=${SHADEPLAY_PYTHON:-/opt/venv/bin/python}
SOURCE=${SHADEPLAY_SOURCE:-/app}
RUN_AS=${SHADEPLAY_UID:-10001}

mkdir -p "$GRADE/results"
rm -f "$RESULTS"
work=$(mktemp -d /tmp/shadeplay-pl.XXXXXX)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/out" "$work/tests" "$work/student"
cp -R "$GRADE/tests/." "$work/tests/"
cp -R "$GRADE/student/." "$work/student/"  # none handed in: the grader says which file is missing
ASSIGNMENT=${SHADEPLAY_ASSIGNMENT:-$work/tests/assignment.toml}

# One render process, llvmpipe with one thread: PrairieLearn's default is 0.9 of a CPU.
export LP_NUM_THREADS=${LP_NUM_THREADS:-1}
export PYTHONPATH=$SOURCE SHADEPLAY_SHADER_DIR=$SOURCE/shaders
export MESA_SHADER_CACHE_DIR=$work/mesa HOME=$work TMPDIR=$work

as_grader=()
if [ "$(id -u)" = 0 ] && [ "$RUN_AS" != 0 ]; then
    chown -R "$RUN_AS:$RUN_AS" "$work"
    as_grader=(setpriv --reuid="$RUN_AS" --regid="$RUN_AS" --clear-groups --no-new-privs --)
fi

echo "shadeplay grader: $ASSIGNMENT, submission $GRADE/student"
"${as_grader[@]}" "$PYTHON" -m server grade "$ASSIGNMENT" "$work/student" --single --format prairielearn \
    --results "$work/out/results.json" --out "$work/out" --workers 1 --no-resume 2>&1
status=$?
echo "grader exited $status"

# Written atomically by the grader (whole or absent): a JSON object is enough to check.
if [ -s "$work/out/results.json" ] && [ "$(head -c 1 "$work/out/results.json")" = "{" ]; then
    cp "$work/out/results.json" "$RESULTS.tmp" && mv "$RESULTS.tmp" "$RESULTS"
else
    echo "no results.json from the grader: writing a not-gradable result"
    message="The grader failed (exit status $status), not your submission: this attempt is not counted. Submit again, and tell your instructor if it happens again."
    printf '{"gradable": false, "score": 0.0, "format_errors": ["%s"], "message": "%s", "tests": []}\n' \
        "$message" "$message" >"$RESULTS.tmp" && mv "$RESULTS.tmp" "$RESULTS"
fi
[ -s "$RESULTS" ]
