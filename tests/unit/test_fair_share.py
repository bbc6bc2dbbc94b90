"""The fair share's turns and limits (server/worker/fair_share.py), on plain asyncio with
stand-in processes and an injected clock: who is granted the next idle process, weighted
by cost; the share of long jobs; short jobs past it; no banked turns; the budget's window
and Retry-After; waiting limits; cancellation."""

from __future__ import annotations

import asyncio

import pytest

from server.worker.fair_share import SHORT_JOB_S, FairShare

LONG = 10 * SHORT_JOB_S
SHORT = SHORT_JOB_S / 2


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def run(coro):
    return asyncio.run(coro)


async def settle() -> None:
    """Lets every task that can run, run (no sleeps: a fixed number of loop turns)."""
    for _ in range(10):
        await asyncio.sleep(0)


class Jobs:
    """Jobs waiting on a FairShare: each a task; ``granted`` lists (who, worker) in order."""

    def __init__(self, fair: FairShare) -> None:
        self.fair, self.granted, self.tasks = fair, [], []

    def submit(self, who: str, cost: float) -> asyncio.Task:
        async def job():
            worker = await self.fair.get(who, cost)
            self.granted.append((who, worker, cost))
            return worker
        task = asyncio.get_running_loop().create_task(job())
        self.tasks.append(task)
        return task

    def finish(self, index: int, seconds: float | None = None) -> None:
        """The index-th granted job ends after ``seconds`` (its cost by default); its process idles."""
        who, worker, cost = self.granted[index]
        self.fair.ended(who, cost, cost if seconds is None else seconds)
        self.fair.put(worker)


def _one_process_order(a_estimate: float, a_takes: float) -> list[str]:
    """Who gets each of 25 turns of one process: a queues 4 jobs (estimated ``a_estimate``,
    each taking ``a_takes`` s), b 30 of 0.1 s (estimated and taken); every job short, so
    that only the turns are tested."""
    async def main():
        fair = FairShare(2, short_s=100.0)
        jobs = Jobs(fair)
        for _ in range(4):
            jobs.submit("a", a_estimate)
        for _ in range(30):
            jobs.submit("b", 0.1)
        await settle()
        fair.put("p0")
        await settle()
        for i in range(25):
            jobs.finish(i, seconds=a_takes if jobs.granted[i][0] == "a" else 0.1)
            await settle()
        return [who for who, _, _ in jobs.granted]
    return run(main())


def test_turns_are_weighted_by_the_time_jobs_take_not_only_their_estimate():
    """a's jobs are estimated as b's but take ten times as long: b gets about ten turns to a's one."""
    order = _one_process_order(0.1, 1.0)
    assert order.count("a") == 3, order


def test_turns_are_weighted_by_cost():
    """One process; A's jobs cost ten times B's: B gets about ten turns for each of A's."""
    order = _one_process_order(1.0, 1.0)
    assert order.count("a") == 3, order  # a's three turns cost 3 s; b's 22 cost 2.2 s
    assert order[:2] == ["a", "b"] and abs(order[:26].count("b") - 10 * order[:26].count("a")) <= 10, order


def test_a_long_job_holds_at_most_the_share_and_another_identity_gets_the_rest():
    async def main():
        fair = FairShare(2)
        jobs = Jobs(fair)
        for _ in range(4):
            jobs.submit("flood", LONG)
        await settle()
        fair.put("p0")
        fair.put("p1")
        await settle()
        assert [g[0] for g in jobs.granted] == ["flood"] and fair.idle == 1  # half of two: one
        victim = jobs.submit("victim", SHORT)
        await settle()
        assert victim.done() and victim.result() == "p1"
        jobs.finish(1)  # the victim's ends: its process is idle again, and flood may not take it
        await settle()
        assert len(jobs.granted) == 2 and fair.idle == 1
        jobs.finish(0)  # flood's first long job ends: its next takes a process
        await settle()
        assert [g[0] for g in jobs.granted] == ["flood", "victim", "flood"]
    run(main())


def test_short_jobs_may_use_every_process_when_nobody_else_waits():
    async def main():
        fair = FairShare(2)
        jobs = Jobs(fair)
        for _ in range(3):
            jobs.submit("a", SHORT)
        fair.put("p0")
        fair.put("p1")
        await settle()
        assert [g[0] for g in jobs.granted] == ["a", "a"]  # past the share of one: nobody else asked
        jobs.submit("b", LONG)
        await settle()
        jobs.finish(0)
        await settle()
        assert jobs.granted[-1][0] == "b"  # b is within its share, a is past it: b first
    run(main())


def test_an_identity_back_from_idle_has_banked_no_turns():
    """b, idle while a worked alone, then both queue: they alternate, b does not get a run of turns."""
    async def main():
        fair = FairShare(2, short_s=100.0)
        jobs = Jobs(fair)
        fair.put("p0")
        for i in range(20):
            jobs.submit("a", 1.0)
            await settle()
            jobs.finish(i)
        for _ in range(6):
            jobs.submit("a", 1.0)
            jobs.submit("b", 1.0)
        await settle()
        for i in range(20, 30):
            jobs.finish(i)
            await settle()
        return [who for who, _, _ in jobs.granted[20:30]]
    order = run(main())
    assert order.count("b") in (5, 6) and "b b b" not in " ".join(order), order


def test_the_budget_counts_one_window_and_says_when_it_frees():
    async def main():
        clock = Clock()
        fair = FairShare(2, budget_s=10.0, window_s=60.0, short_s=100.0, clock=clock)
        jobs = Jobs(fair)
        fair.put("p0")
        jobs.submit("a", 1.0)
        await settle()
        jobs.finish(0, seconds=6.0)  # ended at t=1000
        clock.now += 20.0
        jobs.submit("a", 1.0)
        await settle()
        jobs.finish(1, seconds=5.0)  # ended at t=1020: 11 s in the window
        assert fair.used_s("a") == 11.0 and fair.over_budget("a") and not fair.over_budget("b")
        # Within budget once the first 6 s leave the window, at t=1060: 40 s from now.
        assert fair.retry_after_s("a") == 40
        # Past its budget, a goes after b, although b has used more virtual time.
        jobs.submit("b", 1.0)
        await settle()
        jobs.submit("a", 1.0)  # both wait while b's first job runs: 9.5 s, within b's budget
        jobs.submit("b", 1.0)
        await settle()
        jobs.finish(2, seconds=9.5)  # b's virtual time is now past a's
        await settle()
        assert [g[0] for g in jobs.granted] == ["a", "a", "b", "b"]
        jobs.finish(3, seconds=0.1)
        await settle()
        assert jobs.granted[-1][0] == "a"  # work-conserving: an idle process still takes a's job
        clock.now += 40.0
        assert fair.used_s("a") == 5.0 and not fair.over_budget("a")  # the 6 s of t=1000 left the window
        assert fair.used_s("b") == 9.5 + 0.1
    run(main())


def test_waiting_limit_and_the_exempt_local_user():
    fair = FairShare(2, max_waiting=2)

    async def main():
        jobs = Jobs(fair)
        for _ in range(2):
            jobs.submit("a", LONG)
        for _ in range(5):
            jobs.submit("local", LONG)
        await settle()
        assert fair.full("a") and not fair.full("b") and not fair.full("local")
        fair.put("p0")
        fair.put("p1")
        await settle()
        # local is held to no share: whichever turn order, nothing is left idle for it.
        assert fair.idle == 0
        for t in jobs.tasks:
            t.cancel()
        await settle()
    run(main())


def test_a_cancelled_waiter_leaves_the_queue_and_a_granted_one_gives_its_process_back():
    async def main():
        fair = FairShare(2)
        jobs = Jobs(fair)
        gone = jobs.submit("a", LONG)
        await settle()
        gone.cancel()
        await settle()
        assert fair.waiting() == 0 and fair.snapshot() == {}
        # Granted and cancelled before it ran: the process goes to the next in turn.
        task = asyncio.get_running_loop().create_task(fair.get("b", LONG))
        await settle()
        fair.put("p0")
        task.cancel()  # the grant set the future; the task has not resumed yet
        await settle()
        assert fair.idle == 1 and fair.snapshot() == {}
        nxt = jobs.submit("c", LONG)
        await settle()
        assert nxt.result() == "p0"
    run(main())


@pytest.mark.parametrize("processes, share", [(1, 1), (2, 1), (3, 1), (4, 2), (8, 4)])
def test_the_share_is_half_the_processes_and_at_least_one(processes, share):
    assert FairShare(processes).share == share
