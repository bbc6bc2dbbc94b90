# GitHub Classroom autograding with shadeplay: one test per scene of the assignment, worth
# the scene's points (docs/examples/github-classroom/README.md).
#
# In the assignment's template repository:
#   .github/workflows/classroom.yml   this file
#   .shadeplay/assignment/            the assignment folder (assignment.toml, reference shaders)
#   blinn_phong.frag                  the student's starter file
# The grader runs from a shadeplay checkout pinned below, in a venv with its locked
# dependencies; it grades the push once (python -m server grade … --format jsonl), and each
# test then asks server/grader/classroom.py whether its scene got full credit (exit 0).
# Everything under .shadeplay/ is hidden, so the grader never takes a file there for the
# student's.  GitHub Classroom reads points only from a workflow named "Autograding Tests"
# with one job, "run-autograding-tests" (the reporter's README).
name: Autograding Tests
on:
  - push
  - repository_dispatch
permissions:
  checks: write
  actions: read
  contents: read
jobs:
  run-autograding-tests:
    runs-on: ubuntu-24.04
    if: github.actor != 'github-classroom[bot]'
    timeout-minutes: 20
    steps:
      - name: Checkout the submission
        uses: actions/checkout@v4
      - name: Checkout shadeplay (the grader)
        uses: actions/checkout@v4
        with:
          repository: YOUR-ORG/shadeplay  # where your copy of shadeplay lives
          ref: main                        # better: the commit you calibrated the thresholds on
          path: .shadeplay/src
      - name: Python 3.11 (what the lock is resolved for)
        uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip
          cache-dependency-path: .shadeplay/src/requirements/runtime.txt
      - name: Install the grader
        run: |
          sh .shadeplay/src/scripts/install-system-deps.sh
          python -m venv .shadeplay/venv
          .shadeplay/venv/bin/pip install --require-hashes --only-binary=:all: --no-deps \
              -r .shadeplay/src/requirements/runtime.txt
      # A grade that could not be made (the service failed, a bad assignment file) fails
      # this step, and the tests below do not run: no score is reported rather than a zero.
      - name: Grade the submission
        env:
          PYTHONPATH: .shadeplay/src
        run: >-
          .shadeplay/venv/bin/python -m server grade .shadeplay/assignment/assignment.toml .
          --single --format jsonl --out .shadeplay/grades --no-resume
      # The command grader runs each command with only PATH and HOME set, from the
      # repository's root: hence the cd (python -m finds the server package there).
      - name: The lecture's sphere
        id: scene1
        uses: classroom-resources/autograding-command-grader@v1
        with:
          test-name: The lecture's sphere
          command: cd .shadeplay/src && ../venv/bin/python -m server.grader.classroom ../grades/grades.jsonl "The lecture's sphere"
          timeout: 1
          max-score: 2
      - name: A non-uniformly scaled sphere (the normal matrix)
        id: scene2
        uses: classroom-resources/autograding-command-grader@v1
        with:
          test-name: A non-uniformly scaled sphere (the normal matrix)
          command: cd .shadeplay/src && ../venv/bin/python -m server.grader.classroom ../grades/grades.jsonl "A non-uniformly scaled sphere (the normal matrix)"
          timeout: 1
          max-score: 2
      - name: An attenuated light with ambient
        id: scene3
        uses: classroom-resources/autograding-command-grader@v1
        with:
          test-name: An attenuated light with ambient
          command: cd .shadeplay/src && ../venv/bin/python -m server.grader.classroom ../grades/grades.jsonl "An attenuated light with ambient"
          timeout: 1
          max-score: 2
      - name: Lit from the side and behind (the highlight's N·L gate)
        id: scene4
        uses: classroom-resources/autograding-command-grader@v1
        with:
          test-name: Lit from the side and behind (the highlight's N·L gate)
          command: cd .shadeplay/src && ../venv/bin/python -m server.grader.classroom ../grades/grades.jsonl "Lit from the side and behind (the highlight's N·L gate)"
          timeout: 1
          max-score: 2
      - name: A gold torus
        id: scene5
        uses: classroom-resources/autograding-command-grader@v1
        with:
          test-name: A gold torus
          command: cd .shadeplay/src && ../venv/bin/python -m server.grader.classroom ../grades/grades.jsonl "A gold torus"
          timeout: 1
          max-score: 1
      - name: The teapot
        id: scene6
        uses: classroom-resources/autograding-command-grader@v1
        with:
          test-name: The teapot
          command: cd .shadeplay/src && ../venv/bin/python -m server.grader.classroom ../grades/grades.jsonl "The teapot"
          timeout: 1
          max-score: 1
      - name: Autograding Reporter
        uses: classroom-resources/autograding-grading-reporter@v1
        env:
          SCENE1_RESULTS: "${{ steps.scene1.outputs.result }}"
          SCENE2_RESULTS: "${{ steps.scene2.outputs.result }}"
          SCENE3_RESULTS: "${{ steps.scene3.outputs.result }}"
          SCENE4_RESULTS: "${{ steps.scene4.outputs.result }}"
          SCENE5_RESULTS: "${{ steps.scene5.outputs.result }}"
          SCENE6_RESULTS: "${{ steps.scene6.outputs.result }}"
        with:
          runners: scene1,scene2,scene3,scene4,scene5,scene6
