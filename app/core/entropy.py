"""A conservative estimate of how many bits of randomness a secret holds.

Pure and deliberately pessimistic: a secret is worth no more than its length
times the bits of the smallest character pool it draws from, a character that
repeats or steps from the one before it (``aaaa``, ``abcd``, ``4321``) adds one
bit only, and repetition further along (``abcabcabc``) is caught by how well the
text compresses. Random tokens (``secrets.token_urlsafe(32)``) score far above
128 bits; keyboard patterns and repeated characters score far below.
"""

from __future__ import annotations

import itertools
import math
import string
import zlib

# The character classes a secret's pool is made of; any other character counts as this many.
CHARACTER_CLASSES = (string.ascii_lowercase, string.ascii_uppercase, string.digits)
PUNCTUATION_POOL = len(string.punctuation) + 1  # and the space
OTHER_POOL = 128
PREDICTABLE_CHARACTER_BITS = 1.0
_EMPTY_COMPRESSED = len(zlib.compress(b"", 9))


def character_pool(secret: str) -> int:
    """How many characters the secret's character classes hold together."""
    pool = sum(len(chars) for chars in CHARACTER_CLASSES if any(c in chars for c in secret))
    if any(c in string.punctuation or c == " " for c in secret):
        pool += PUNCTUATION_POOL
    if any(not c.isascii() or not c.isprintable() for c in secret):
        pool += OTHER_POOL
    return pool


def pattern_bits(secret: str) -> float:
    """Bits of the characters one by one: log2(pool) each, one bit for a repeat or a step."""
    if not secret:
        return 0.0
    per_character = math.log2(max(character_pool(secret), 2))
    bits = per_character
    for previous, current in itertools.pairwise(secret):
        predictable = abs(ord(current) - ord(previous)) <= 1
        bits += PREDICTABLE_CHARACTER_BITS if predictable else per_character
    return bits


def compression_bits(secret: str) -> float:
    """An upper bound from zlib: repeated fragments compress to little."""
    return 8.0 * max(0, len(zlib.compress(secret.encode("utf-8"), 9)) - _EMPTY_COMPRESSED)


def estimated_entropy_bits(secret: str) -> float:
    """The smaller of the two estimates, in bits."""
    return min(pattern_bits(secret), compression_bits(secret))
