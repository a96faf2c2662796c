"""Bearer tokens for crowd sessions: random, shown once, stored only as a sha256 digest.

Tokens carry 256 bits of randomness, so an unsalted digest is enough: a stolen database row
cannot be turned back into a working token.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets

TOKEN_BYTES = 32


def new_token() -> str:
    """A fresh URL-safe bearer token (43 characters)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def hash_token(token: str) -> str:
    """The hex sha256 of ``token``: what ``crowd_sessions.token_hash`` stores."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def token_matches(token: str, token_hash: str) -> bool:
    """Constant-time check of a presented token against a stored digest."""
    return hmac.compare_digest(hash_token(token), token_hash)
