"""Who is asking: bearer tokens, the identities they stand for, and the HTTP dependency
that resolves the caller of a request (web side, no GL)."""
