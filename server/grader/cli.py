"""``python -m server grade ASSIGNMENT SUBMISSIONS…``: the instructor's command.

Grades one submission or a class folder against an assignment file
(server/grader/assignment.py) on a running service (``--url``, with ``--token`` or
``SHADEPLAY_TOKEN`` when it asks for one) or, by default, on one embedded in this process.
Writes, into ``--out`` (default ``./grades``), what ``--format`` asks for:

- ``jsonl``: ``grades.jsonl``, one outcome per student (server/grader/outcome.py);
- ``canvas``: ``canvas.csv``, Canvas's gradebook import (``--roster``: its export, to match);
- ``moodle``: ``moodle.csv``, Moodle's grade import by idnumber or email;
- ``html``: ``report/index.html``, the class report, a page per student;
- ``gradescope`` / ``prairielearn``: the platform's ``results.json`` (one submission;
  ``--results`` says where).

Exit status: 0 when every submission got a grade (a format error is a grade), 1 when some
could not be graded (the service failed: grade them again; the run resumes), 2 when
nothing could be (a bad assignment file, no service, a refused token).
"""

from __future__ import annotations

import argparse
import asyncio
import importlib
import os
import shutil
import statistics
import sys
import time
import traceback
from pathlib import Path

from server.errors import ShadeplayError
from server.grader import outcome as outcomes_of
from server.grader.assignment import load, schema_text
from server.grader.client import Embedded, GraderError, Lazy, Remote
from server.grader.jsonl import write_atomic
from server.grader.resume import Outcomes
from server.grader.submissions import discover, read

FORMATS = ("jsonl", "canvas", "moodle", "html", "gradescope", "prairielearn")
NEEDS_IMAGES = {"html", "prairielearn"}
SINGLE = {"gradescope", "prairielearn"}


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m server grade", description=(
        "Grade one submission or a class folder against an assignment file, on a service embedded in this "
        "command or a running one (--url); write the outputs --format asks for into --out "
        "(docs/autograding.md)."))
    ap.add_argument("assignment", type=Path, nargs="?", help="the assignment file (TOML)")
    ap.add_argument("submissions", type=Path, nargs="*", help="a submission (file or folder), or a class folder")
    ap.add_argument("--schema", action="store_true", help="print the assignment file's JSON Schema and exit")
    ap.add_argument("--url", help="a running service (default: one embedded in this command)")
    ap.add_argument("--token", default=os.environ.get("SHADEPLAY_TOKEN"),
                    help="bearer token for --url (default: $SHADEPLAY_TOKEN)")
    ap.add_argument("--out", type=Path, default=Path("grades"), help="where the outputs go (default ./grades)")
    ap.add_argument("--format", default="jsonl,canvas,html",
                    help=f"comma-separated, of {', '.join(FORMATS)} (default jsonl,canvas,html)")
    ap.add_argument("--results", type=Path, help="gradescope/prairielearn: the results.json to write "
                                                 "(default OUT/results.json)")
    ap.add_argument("--roster", type=Path, help="canvas/moodle: the gradebook export to match students against")
    ap.add_argument("--column", help="canvas/moodle: the gradebook column (default: the assignment's title)")
    ap.add_argument("--single", action="store_true", help="each path is one submission, whatever it holds")
    ap.add_argument("--workers", type=int, help="embedded: render processes (default: one per CPU, at most 8)")
    ap.add_argument("--parallel", type=int, help="submissions in flight at once (default: the embedded "
                                                 "service's workers, or 4 on a running service)")
    ap.add_argument("--retries", type=int, default=2, help="grade a not-gradable submission again this many times")
    ap.add_argument("--no-resume", action="store_true", help="grade every submission again")
    ap.add_argument("--images", action="store_true", help="jsonl: keep each scene's images in grades.jsonl")
    return ap


async def grade_all(assignment, subs: list, service, out: Path, parallel: int, retries: int, resume: bool,
                    images: bool, progress=None) -> list[dict]:
    kept = Outcomes(out)
    gate = asyncio.Semaphore(parallel)
    resumed: list[str] = []

    async def one(student: str, path: Path) -> dict:
        sub = read(student, path, assignment)
        # Unchanged since the last run (its format errors on disk are in the fingerprint too).
        if resume and (old := kept.get(student, sub.fingerprint, images)) is not None:
            result = dict(old, resumed=True)
        elif sub.problems:
            result = outcomes_of.format_error(assignment, sub, sub.problems)
        else:
            body = assignment.grade_request(sub.sources, include_images=images)
            async with gate:
                for attempt in range(retries + 1):
                    result = outcomes_of.from_graded(assignment, sub, await service.grade(body, assignment.time_budget_s))
                    if result["status"] != "not_gradable":
                        break
        if not result.pop("resumed", False):
            kept.put(result)
        else:
            resumed.append(student)
        if progress is not None:
            progress(result)
        return result

    results = list(await asyncio.gather(*(one(s, p) for s, p in subs)))
    if resumed:
        print(f"{len(resumed)} unchanged since the last run, not graded again: {', '.join(resumed[:10])}"
              f"{' …' if len(resumed) > 10 else ''} (--no-resume grades them again)", file=sys.stderr)
    return results


def _write(args, assignment, results: list[dict], formats: list[str]) -> list[Path]:
    out, written = args.out, []
    if "jsonl" in formats:
        from server.grader.jsonl import write_jsonl

        write_jsonl(out / "grades.jsonl", results, images=args.images)
        written.append(out / "grades.jsonl")
    roster = None
    if args.roster and ({"canvas", "moodle"} & set(formats)):
        from server.grader.gradebook import read_roster

        roster = read_roster(args.roster)
    if roster and args.column and not any(k == args.column or k.startswith(f"{args.column} (") for k in roster[0]):
        print(f"warning: --column {args.column!r} is no column of {args.roster}: Canvas will make it a new "
              "assignment (give the column's title as the gradebook export writes it)", file=sys.stderr)
    for fmt, name in (("canvas", "canvas.csv"), ("moodle", "moodle.csv")):
        if fmt in formats:
            from server.grader import gradebook

            text, unmatched = getattr(gradebook, f"{fmt}_csv")(assignment, results, roster, column=args.column)
            write_atomic(out / name, text)
            written.append(out / name)
            for student in unmatched:
                print(f"warning: {student} matches no student of {args.roster}; left out of {name}", file=sys.stderr)
    if "html" in formats:
        from server.grader.report import write_report

        written.append(write_report(out / "report", assignment, results))
    for fmt in SINGLE & set(formats):
        mod = importlib.import_module(f"server.grader.{fmt}")
        path = args.results or out / "results.json"
        mod.write(path, mod.results(assignment, results[0]))
        written.append(path)
    return written


def _summary(results: list[dict]) -> str:
    by = {k: sum(r["status"] == k for r in results) for k in ("graded", "format_error", "not_gradable")}
    graded = [r["points"] for r in results if r["status"] == "graded"]
    median = (f"; median of the graded {round(statistics.median(graded), 2):g} / {results[0]['max_points']:g} points"
              if graded else "")
    # The words of docs/autograding.md's three kinds of outcome.
    return (f"{len(results)} submissions: {by['graded']} graded, {by['format_error']} format errors (0 points: "
            f"not gradable as handed in), {by['not_gradable']} not gradable (the service failed: run again){median}")


def grade_main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.schema:
        sys.stdout.write(schema_text())
        return 0
    if args.assignment is None or not args.submissions:
        _parser().print_usage(sys.stderr)
        print("python -m server grade: give an assignment file and at least one submission", file=sys.stderr)
        return 2
    formats = [f.strip() for f in args.format.split(",") if f.strip()]
    if unknown := [f for f in formats if f not in FORMATS]:
        print(f"python -m server grade: unknown --format {', '.join(unknown)} (one of {', '.join(FORMATS)})", file=sys.stderr)
        return 2
    try:
        return asyncio.run(_main(args, formats))
    except (ShadeplayError, GraderError, FileNotFoundError) as exc:
        print(f"python -m server grade: {getattr(exc, 'message', None) or exc}", file=sys.stderr)
        return 2
    except Exception:
        # A platform's results.json must exist even when the grader itself fails.
        trace = traceback.format_exc()
        print(trace, file=sys.stderr)
        if "gradescope" in formats:
            from server.grader.gradescope import crash_results, write

            write(args.results or args.out / "results.json", crash_results(trace.strip().splitlines()[-1]))
        return 2


async def _main(args, formats: list[str]) -> int:
    assignment = load(args.assignment)
    subs = discover(args.submissions, assignment, single=args.single or bool(SINGLE & set(formats)))
    if SINGLE & set(formats) and len(subs) != 1:
        raise GraderError(f"--format {'/'.join(SINGLE & set(formats))} grades one submission; these paths hold {len(subs)}")
    if not subs:
        raise GraderError("the paths hold no submission")
    args.out.mkdir(parents=True, exist_ok=True)
    service = Remote(args.url, args.token) if args.url else Embedded(args.workers)
    parallel = args.parallel or (4 if args.url else service.workers)
    service = Lazy(service)
    from tqdm import tqdm

    start = time.monotonic()
    # On stderr when it is a terminal (disable=None), never in a log; a terminal that reports
    # no size (a bare pty) gets 80 × 24 rather than no bar at all (tqdm shows none in 0 rows).
    size = shutil.get_terminal_size((80, 24))
    with tqdm(total=len(subs), unit="submission", file=sys.stderr, disable=None, ncols=size.columns or 80,
              nrows=size.lines or 24) as bar:
        def progress(result: dict) -> None:
            bar.set_postfix_str(f"{result['student']}: {result['points'] if result['points'] is not None else '—'}",
                                refresh=False)
            bar.update(1)

        async with service:
            results = await grade_all(assignment, subs, service, args.out, max(1, parallel), max(0, args.retries),
                                      not args.no_resume, args.images or bool(NEEDS_IMAGES & set(formats)), progress)
    written = _write(args, assignment, results, formats)
    print(f"{_summary(results)}; {time.monotonic() - start:.1f} s", file=sys.stderr)
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 1 if any(r["status"] == "not_gradable" for r in results) else 0
