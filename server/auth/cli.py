"""python -m server token add NAME --role ROLE · token list · token revoke NAME
· token import roster.csv --out tokens.csv [--role student]

The store is the deployment's (SHADEPLAY_TOKENS_FILE, else the jobs database
SHADEPLAY_JOBS_DB).  ``add`` prints the token and nothing else on stdout, so that it can
be captured; everything for a person goes to stderr.  A refused operation exits 2.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys

from server.auth.identity import ROLES
from server.auth.tokens import TokenError, TokenStore


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m server token", description="bearer tokens of this deployment")
    sub = parser.add_subparsers(dest="action", required=True)
    add = sub.add_parser("add", help="make a token for NAME and print it (once: only its hash is kept)")
    add.add_argument("name")
    add.add_argument("--role", required=True, choices=ROLES)
    sub.add_parser("list", help="name, role, created and revoked of every token (never the tokens)")
    revoke = sub.add_parser("revoke", help="revoke NAME's active token")
    revoke.add_argument("name")
    imp = sub.add_parser("import", help="a token for each person of a roster CSV, written to --out as name,role,token")
    imp.add_argument("roster")
    imp.add_argument("--out", required=True, help="a new file (mode 0600); refused if it exists")
    imp.add_argument("--role", default="student", choices=ROLES)
    return parser


def roster_names(path: str) -> list[str]:
    """The names of a roster CSV: its ``name`` column, else its ``email`` column, else its
    first; the first row is the header.  Blank cells are left out."""
    with open(path, newline="", encoding="utf-8-sig") as f:  # -sig: a spreadsheet's BOM
        rows = list(csv.reader(f))
    if not rows:
        return []
    header = [cell.strip().lower() for cell in rows[0]]
    column = header.index("name") if "name" in header else header.index("email") if "email" in header else 0
    return [row[column].strip() for row in rows[1:] if len(row) > column and row[column].strip()]


def _import(store: TokenStore, roster: str, out: str, role: str) -> int:
    names = roster_names(roster)
    try:
        # O_EXCL: never overwrite a file of tokens handed out before; 0600: tokens are secrets.
        fd = os.open(out, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        print(f"python -m server token import: {out} exists; give a new file", file=sys.stderr)
        return 2
    added = skipped = 0
    with os.fdopen(fd, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["name", "role", "token"])
        for name in names:
            try:
                token = store.add(name, role)
            except TokenError as exc:
                print(f"skipped {name}: {exc}", file=sys.stderr)
                skipped += 1
                continue
            writer.writerow([name, role, token])
            f.flush()  # a token added is a token written, whatever happens next
            added += 1
    print(f"{added} token(s) written to {out}, {skipped} skipped", file=sys.stderr)
    return 0


def token_main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)  # a bad role: argparse's usage message, exit 2
    from server.config import Settings

    try:
        store = TokenStore.open(Settings())
        if args.action == "add":
            print(store.add(args.name, args.role))
            print(f"token for {args.name!r} ({args.role}): shown once, only its SHA-256 is kept", file=sys.stderr)
        elif args.action == "list":
            print("name\trole\tcreated\trevoked")
            for info in store.list():
                print(f"{info.name}\t{info.role}\t{info.created}\t{info.revoked or '-'}")
        elif args.action == "revoke":
            if not store.revoke(args.name):
                print(f"python -m server token revoke: {args.name!r} holds no active token", file=sys.stderr)
                return 2
            print(f"revoked {args.name!r}'s token", file=sys.stderr)
        else:
            return _import(store, args.roster, args.out, args.role)
    except TokenError as exc:
        print(f"python -m server token {args.action}: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"python -m server token {args.action}: {exc.strerror}: {exc.filename}", file=sys.stderr)
        return 2
    return 0
