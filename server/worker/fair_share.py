"""Fair share: which waiting job gets the next idle render process (docs/reliability.md,
"Fair share between identities").

Each identity (a token's name; "anonymous" for every caller without one) has a queue of
its own.  When a process is idle, the identity with the least *virtual time* among those
allowed a process goes next, and its oldest job gets the process (start-time fair
queueing): starting a job adds its estimated seconds to its identity's virtual time, and
its end corrects that to the seconds it took.  An identity that was idle starts at the
virtual time of the job that started last, so it cannot bank turns while away.  Turns are
thus weighted by cost: a student of 10 s renders gets one while a student of 10 ms
renders gets a thousand.

The limits, each per identity:

* share: at most ``share`` processes (half of them, at least one) hold jobs estimated
  longer than ``short_s``.  A short job may take one more idle process only when no other
  identity's job could have it.  So another identity's next job waits at most for a short
  job, never for a long one; the price is that a lone identity of long jobs gets half the
  processes even when nobody else is asking;
* waiting: at most ``max_waiting`` jobs queued (:meth:`FairShare.refuse_if_full`: 429);
* budget: render seconds measured over the last ``window_s``.  An identity past
  ``budget_s`` goes after every identity within its budget (work-conserving: an idle
  process still takes its jobs), and the routes refuse a student's new request (429, with
  the seconds until enough of the window has passed: :meth:`FairShare.retry_after_s`).

``exempt`` names (SHADEPLAY_AUTH=off's one local user) are never held to a limit.  Pure
asyncio and the clock: no process is touched here (the pool hands in its workers).
"""

from __future__ import annotations

import asyncio
import itertools
import math
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Generic, TypeVar

W = TypeVar("W")

# A job estimated at most this long may take a process past its identity's share when
# nobody else's job could: what another identity may then wait for.  The estimate is within
# 0.58-2.15x of the time taken (server/admission.py), so such a job takes at most ~0.5 s.
SHORT_JOB_S = 0.25
WINDOW_S = 60.0


@dataclass(eq=False)
class _Ticket(Generic[W]):
    who: str
    cost_s: float
    seq: int
    future: asyncio.Future = field(repr=False)
    exempt: bool = False


class FairShare(Generic[W]):
    def __init__(self, processes: int, *, max_waiting: int = 16, budget_s: float = 0.0,
                 window_s: float = WINDOW_S, short_s: float = SHORT_JOB_S,
                 exempt: frozenset[str] = frozenset({"local"}), clock: Callable[[], float] = time.monotonic) -> None:
        """``budget_s`` 0: no budget."""
        self.share = max(1, processes // 2)
        self.max_waiting, self.budget_s, self.window_s, self.short_s = max_waiting, budget_s, window_s, short_s
        self.exempt, self.clock = exempt, clock
        self._idle: deque[W] = deque()
        self._queues: dict[str, deque[_Ticket[W]]] = {}
        self._running: Counter[str] = Counter()
        self._long: Counter[str] = Counter()  # of those running, the jobs longer than short_s
        self._vtime: dict[str, float] = {}
        self._v = 0.0  # the virtual time of the job that started last
        self._used: dict[str, deque[tuple[float, float]]] = {}  # (ended at, seconds) per identity
        self._seq = itertools.count()

    # --- the processes ---------------------------------------------------------------

    @property
    def idle(self) -> int:
        return len(self._idle)

    def put(self, worker: W) -> None:
        """An idle process: the next allowed job takes it."""
        self._idle.append(worker)
        self._dispatch()

    async def get(self, who: str, cost_s: float, exempt: bool = False) -> W:
        """An idle process for ``who``'s job of about ``cost_s`` seconds, when its turn comes.
        The caller must call :meth:`ended` once the job is over (or never started)."""
        ticket = _Ticket(who, max(0.0, cost_s), next(self._seq), asyncio.get_running_loop().create_future(),
                         exempt or who in self.exempt)
        if not self._active(who):
            self._vtime[who] = max(self._vtime.get(who, 0.0), self._v)
        self._queues.setdefault(who, deque()).append(ticket)
        self._dispatch()
        try:
            return await ticket.future
        except asyncio.CancelledError:
            if ticket.future.done() and not ticket.future.cancelled():
                # Granted just as the caller gave up: the process goes to the next in turn.
                self.ended(who, ticket.cost_s, 0.0)
                self.put(ticket.future.result())
            else:
                self._drop(ticket)
            raise

    def ended(self, who: str, cost_s: float, seconds: float) -> None:
        """A job of ``who`` granted by :meth:`get` is over, after ``seconds`` on its process."""
        self._running[who] -= 1
        if cost_s > self.short_s:
            self._long[who] -= 1
        self._vtime[who] = self._vtime.get(who, 0.0) + seconds - cost_s
        if seconds > 0:
            self._used.setdefault(who, deque()).append((self.clock(), seconds))
        self._dispatch()  # a share freed may let a waiting job onto an idle process

    # --- what the limits say -------------------------------------------------------------

    def waiting(self, who: str | None = None) -> int:
        """Jobs queued: ``who``'s, or everyone's."""
        if who is not None:
            return len(self._queues.get(who, ()))
        return sum(len(q) for q in self._queues.values())

    def full(self, who: str) -> bool:
        """Whether ``who`` has as many jobs waiting as one identity may."""
        return who not in self.exempt and self.waiting(who) >= self.max_waiting

    def used_s(self, who: str) -> float:
        """Render seconds ``who``'s jobs took that ended within the last window."""
        used = self._used.get(who)
        if not used:
            return 0.0
        horizon = self.clock() - self.window_s
        while used and used[0][0] <= horizon:
            used.popleft()
        return sum(s for _, s in used)

    def over_budget(self, who: str) -> bool:
        return bool(self.budget_s) and who not in self.exempt and self.used_s(who) >= self.budget_s

    def retry_after_s(self, who: str) -> int:
        """Whole seconds until ``who`` is within its budget again (at least 1)."""
        used = self._used.get(who, deque())
        excess, now = self.used_s(who) - self.budget_s, self.clock()
        for ended_at, seconds in used:
            excess -= seconds
            if excess < 0:
                return max(1, math.ceil(ended_at + self.window_s - now))
        return 1

    def snapshot(self) -> dict[str, dict]:
        """Per identity with work or recent use: waiting, running, used_s (admins' /healthz)."""
        names = {n for n, q in self._queues.items() if q} | {n for n, c in self._running.items() if c} | set(self._used)
        return {n: {"waiting": self.waiting(n), "running": self._running[n], "used_s": round(self.used_s(n), 3)}
                for n in sorted(names)}

    # --- the turn ------------------------------------------------------------------------

    def _active(self, who: str) -> bool:
        return bool(self._queues.get(who)) or self._running[who] > 0

    def _drop(self, ticket: _Ticket[W]) -> None:
        queue = self._queues.get(ticket.who)
        if queue is not None:
            try:
                queue.remove(ticket)
            except ValueError:
                pass
            if not queue:
                del self._queues[ticket.who]

    def _within_share(self, ticket: _Ticket[W]) -> bool:
        """A long job while its identity's long jobs hold fewer than ``share`` processes; a
        short one while all its jobs do."""
        if ticket.exempt:
            return True
        if ticket.cost_s > self.short_s:
            return self._long[ticket.who] < self.share
        return self._running[ticket.who] < self.share

    def _pick(self) -> _Ticket[W] | None:
        heads = [q[0] for q in self._queues.values() if q]
        if not heads:
            return None
        order = lambda t: (self.over_budget(t.who), self._vtime.get(t.who, 0.0), t.seq)
        allowed = [t for t in heads if self._within_share(t)]
        if allowed:
            return min(allowed, key=order)
        # Past every waiting identity's share: a short job may still take the idle process.
        short = [t for t in heads if t.cost_s <= self.short_s]
        return min(short, key=order) if short else None

    def _dispatch(self) -> None:
        while self._idle:
            ticket = self._pick()
            if ticket is None:
                return
            self._drop(ticket)
            if ticket.future.done():  # cancelled while queued (get() drops it as well)
                continue
            who = ticket.who
            self._running[who] += 1
            if ticket.cost_s > self.short_s:
                self._long[who] += 1
            self._v = self._vtime.get(who, 0.0)
            self._vtime[who] = self._v + ticket.cost_s
            ticket.future.set_result(self._idle.popleft())
