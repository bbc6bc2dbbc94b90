"""The benchmarks (docs/benchmarks.md): each runs from the repository root as
``.venv/bin/python -m bench.<name>`` and takes ``--smoke``, a tiny run (one repeat, the
smallest sizes, no bench-only peer) that tests/unit/test_benches.py runs so that none rots.
What they share with the tests is in support/; bench-only dependencies are in
requirements/bench.txt (pyproject.toml's bench extra, locked)."""

SMOKE_HELP = "a tiny run that only checks the bench works (tests/unit/test_benches.py): its numbers mean nothing"
