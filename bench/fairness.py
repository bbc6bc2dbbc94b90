"""Fair share under each flood: another student's 64² render (p50, p95, longest) while one
student floods a live service with eight connections of the costliest admitted render, two
of the largest admitted sweep, 100 async grades, or all three (support/flood.py), each on a
fresh server (no backlog carried from one flood to the next); and the probe alone.

    .venv/bin/python -m bench.fairness [--seconds 20] [--smoke]

Two render processes, SHADEPLAY_AUTH=required with tokens, the default limits and render
timeout; the sweep timeout at 60 s (as tests/robustness/test_fairness.py), so that the
largest admitted sweep takes a minute, not five.  ``--smoke``: the renders' flood alone,
probed for 1 s.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench import SMOKE_HELP
from server.auth.tokens import FileTokenStore
from support.flood import Flood
from support.live import LiveServer

FLOODS = {
    "none (the probe alone)": {"connections": 0, "sweeps": 0, "grades": 0},
    "8 connections of the costliest render": {"connections": 8, "sweeps": 0, "grades": 0},
    "2 connections of the largest sweep": {"connections": 0, "sweeps": 2, "grades": 0},
    "100 async grades of 32 scenes": {"connections": 0, "sweeps": 0, "grades": 100},
    "all three at once": {"connections": 8, "sweeps": 2, "grades": 100},
}


def one(kind: dict, seconds: float, folder: Path) -> dict:
    store = FileTokenStore(folder / "tokens.json")
    tokens = {name: {"Authorization": f"Bearer {store.add(name, role)}"}
              for name, role in (("flooder", "student"), ("probe", "student"), ("root", "admin"))}
    server = LiveServer(workers=2, data_dir=folder, auth="required", tokens_file=str(folder / "tokens.json"),
                        tradeoff_timeout_s="60", long_request_timeout_s="120", log_level="WARNING")
    flood = Flood(server.url, tokens["flooder"], tokens["probe"], duration_s=seconds, **kind)

    def started() -> bool:
        if not any(kind.values()):
            return True
        share = server.client.get("/healthz", headers=tokens["root"]).json()["fair_share"]
        return share.get("flooder", {}).get("running", 0) >= 1

    try:
        flood.run(started)
    finally:
        server.stop()
        flood.join()
    return {**flood.percentiles(), "ok": all(s == 200 for _, s in flood.probes), "side": flood.side,
            "sweep": flood.sweep, "statuses": dict(flood.statuses)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="probing time per flood")
    parser.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = parser.parse_args()
    floods = dict(list(FLOODS.items())[1:2]) if args.smoke else FLOODS
    seconds = 1.0 if args.smoke else args.seconds
    rows = []
    for name, kind in floods.items():
        with tempfile.TemporaryDirectory(prefix="sp-fair-") as tmp:
            r = one(kind, seconds, Path(tmp))
        rows.append((name, r))
        print(f"{name}: {r}", flush=True)
    print(f"\nAnother student's 64² render every 0.2 s for {seconds:g} s while one student floods "
          "(2 render processes):\n")
    print("| flood | renders | p50 ms | p95 ms | longest ms | all 200 |")
    print("|---|---:|---:|---:|---:|---|")
    for name, r in rows:
        print(f"| {name} | {r['n']} | {r['p50_s'] * 1e3:.0f} | {r['p95_s'] * 1e3:.0f} | {r['max_s'] * 1e3:.0f} | "
              f"{'yes' if r['ok'] else 'no'} |")


if __name__ == "__main__":
    main()
