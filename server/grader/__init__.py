"""Grading where instructors already grade: the assignment file, ``python -m server grade``,
and what it writes for Gradescope, PrairieLearn, Canvas, Moodle and the class report
(docs/autograding.md)."""
