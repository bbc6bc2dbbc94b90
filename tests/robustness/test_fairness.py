"""The fair share's figure: while one student floods a live service at their limits (eight
connections of the costliest render admitted, two of the largest sweep admitted, 100 async
grades of 32 scenes; support/flood.py), another student's 64² render every 0.2 s has a p95
of at most 1 s (the issue's figure), and every one of them is answered 200.

Two render processes, SHADEPLAY_AUTH=required with tokens, the default render timeout and
limits; the sweep's timeout is lowered to 60 s (from 300) so that its largest admitted
sweep is minutes shorter.  Marked ``serial``: its figure is the service's, measured alone
(`make test` runs it after the parallel run).  The figures are printed; docs/reliability.md
records them."""

from __future__ import annotations

import pytest

from server.auth.tokens import FileTokenStore
from support.flood import Flood
from tests.live import LiveServer

pytestmark = pytest.mark.serial
P95_S = 1.0  # the figure


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    d = tmp_path_factory.mktemp("fairness")
    store = FileTokenStore(d / "tokens.json")
    tokens = {name: {"Authorization": f"Bearer {store.add(name, role)}"}
              for name, role in (("flooder", "student"), ("probe", "student"), ("root", "admin"))}
    server = LiveServer(workers=2, data_dir=d, auth="required", tokens_file=str(d / "tokens.json"),
                        tradeoff_timeout_s="60", long_request_timeout_s="120", log_level="WARNING")
    yield server, tokens
    server.stop()


def test_another_students_render_is_answered_within_a_second_while_one_floods(served):
    server, tokens = served
    flood = Flood(server.url, tokens["flooder"], tokens["probe"], duration_s=20.0)

    def started() -> bool:
        share = server.client.get("/healthz", headers=tokens["root"]).json()["fair_share"]
        return share.get("flooder", {}).get("running", 0) >= 1

    try:
        flood.run(started)
        share = server.client.get("/healthz", headers=tokens["root"]).json()["fair_share"]
    finally:
        server.stop()
        flood.join()
    figures = flood.percentiles()
    print(f"\nfairness: costliest render {flood.side}² msaa 4 supersample 2, sweep {flood.sweep}; "
          f"probe {figures['n']} renders, p50 {figures['p50_s'] * 1e3:.0f} ms, p95 {figures['p95_s'] * 1e3:.0f} ms, "
          f"max {figures['max_s'] * 1e3:.0f} ms; flood answers {dict(flood.statuses)}; at the end {share}")
    assert {status for _, status in flood.probes} == {200}, flood.probes
    # The flood was at its limits: renders admitted and refused, async grades past the limit refused.
    # (A sweep waits behind the flooder's own renders, setting by setting: admitted, it is
    # seldom answered within the probe's 20 s.)
    assert flood.statuses[("render", 200)] >= 1 and flood.sweep is not None
    assert flood.statuses[("grade", 202)] == 8
    assert flood.statuses[("grade", 429)] == flood.grades - 8
    assert figures["p95_s"] <= P95_S, figures
