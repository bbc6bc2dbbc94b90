"""The caller of a request: a name and a role, the roles ranked student < instructor < admin."""

from __future__ import annotations

from contextvars import ContextVar
from dataclasses import dataclass
from typing import Literal, get_args

Role = Literal["student", "instructor", "admin"]
ROLES: tuple[str, ...] = get_args(Role)
RANK = {role: rank for rank, role in enumerate(ROLES)}


@dataclass(frozen=True)
class Identity:
    """Who sent a request.  ``anonymous``: no token was sent (auth "optional")."""

    name: str
    role: Role
    anonymous: bool = False

    def __post_init__(self) -> None:
        if self.role not in RANK:
            raise ValueError(f"unknown role {self.role!r}: one of {', '.join(ROLES)}")

    def at_least(self, role: str) -> bool:
        """Whether this identity's role ranks at or above ``role``."""
        return RANK[self.role] >= RANK[role]


LOCAL = Identity("local", "admin")
ANONYMOUS = Identity("anonymous", "student", anonymous=True)

# Who the work in this context is for: set where a request is identified (server/auth/http.py)
# and by the job runner for a job's owner; read by the render pool's fair share.  Tasks
# started within a request (a batch's scenes, a grade's pairs) inherit it.  None: the local user.
asking: ContextVar[Identity | None] = ContextVar("shadeplay_asking", default=None)
