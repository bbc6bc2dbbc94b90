"""The caller of a request, resolved from its ``Authorization: Bearer <token>`` header
(RFC 6750) under this deployment's mode (Settings.auth_mode):

- off: every request is the local admin; the header is not read;
- optional: a token names the caller; no header at all is an anonymous student;
- required: every request needs a token.

A header that is present but not a usable bearer token is a 401 in every mode but off,
never a 5xx.  The identity goes on ``request.state.identity`` (the access log names it).
"""

from __future__ import annotations

import re
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.auth.identity import ANONYMOUS, LOCAL, Identity, asking
from server.auth.tokens import MAX_TOKEN_CHARS, TokenStore
from server.errors import ShadeplayError

REALM = 'Bearer realm="shadeplay"'
LOC = ["header", "Authorization"]
# RFC 6750's b64token.
B64TOKEN = re.compile(r"[A-Za-z0-9\-._~+/]+=*")

# Only declares the scheme in /openapi.json (components.securitySchemes.bearer and each
# protected operation's "security"); identify() reads the header itself, to tell a missing
# header from a malformed one.
bearer_scheme = HTTPBearer(scheme_name="bearer", auto_error=False,
                           description="a token from `python -m server token add NAME --role ROLE`")


def unauthorized(message: str, error: str | None = None) -> ShadeplayError:
    challenge = REALM + (f', error="{error}"' if error else "")
    return ShadeplayError("unauthorized", message, status=401, loc=LOC, headers={"WWW-Authenticate": challenge})


def forbidden(message: str) -> ShadeplayError:
    return ShadeplayError("forbidden", message, status=403,
                          headers={"WWW-Authenticate": REALM + ', error="insufficient_scope"'})


def _bearer_token(request: Request) -> str | None:
    """The token of the request's Authorization header, None without one; 401 if malformed."""
    values = request.headers.getlist("authorization")
    if not values:
        return None
    if len(values) > 1:
        raise unauthorized("send one Authorization header, not several", "invalid_request")
    scheme, _, token = values[0].strip().partition(" ")
    if scheme.lower() != "bearer":
        # RFC 6750 §3: another scheme is no bearer credentials at all: the bare challenge.
        raise unauthorized("the Authorization header must be 'Bearer <token>'")
    token = token.strip()
    if not token:
        raise unauthorized("the Authorization header says Bearer but carries no token", "invalid_token")
    if len(token) > MAX_TOKEN_CHARS or not B64TOKEN.fullmatch(token):
        raise unauthorized("the bearer token is not one this service issues", "invalid_token")
    return token


async def identify(request: Request,
                   _: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)]) -> Identity:
    """Who sent ``request``, or a 401 saying what is missing or wrong."""
    mode = request.app.state.settings.auth_mode
    if mode == "off":
        identity = LOCAL
    else:
        token = _bearer_token(request)
        if token is None:
            if mode != "optional":
                raise unauthorized("this route needs a bearer token: send 'Authorization: Bearer <token>' "
                                   "(an instructor makes one with python -m server token add)")
            identity = ANONYMOUS
        else:
            store: TokenStore = request.app.state.tokens
            # A digest lookup (SQLite by index, or a dict re-read when the file changed):
            # microseconds, so it runs on the event loop rather than in a thread.
            found = store.lookup(token)
            if found is None:
                raise unauthorized("unknown or revoked token", "invalid_token")
            identity = found
    request.state.identity = identity
    asking.set(identity)  # the render pool's fair share reads it (server/worker/fair_share.py)
    return identity


def require(role: str):
    """A dependency: the caller, if their role ranks at least ``role``; 401 for an anonymous
    caller (a token may help), 403 for one whose token's role is too low."""

    async def check(identity: Annotated[Identity, Depends(identify)]) -> Identity:
        if not identity.at_least(role):
            if identity.anonymous:
                raise unauthorized(f"this route needs a bearer token of role {role}")
            raise forbidden(f"this route is for role {role}; {identity.name!r} is {identity.role}")
        return identity

    return check


require_admin = require("admin")
