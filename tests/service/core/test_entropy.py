"""The secret-strength estimate: random tokens score high, repetition and runs score low."""

from __future__ import annotations

import base64
import random
import string

from hypothesis import given
from hypothesis import strategies as st

from app.core.config import MIN_PRODUCTION_SECRET_BITS
from app.core.entropy import character_pool, estimated_entropy_bits, pattern_bits

printable = st.text(alphabet=string.printable.strip(), min_size=1, max_size=8)


@given(st.integers(min_value=0, max_value=2**64), st.integers(min_value=32, max_value=64))
def test_a_random_token_passes(seed: int, size: int) -> None:
    """Tokens as ``secrets.token_urlsafe`` makes them, from seeded pseudo-random bytes."""
    random_bytes = random.Random(seed).randbytes(size)
    token = base64.urlsafe_b64encode(random_bytes).decode().rstrip("=")
    assert estimated_entropy_bits(token) >= MIN_PRODUCTION_SECRET_BITS


@given(st.characters(codec="utf-8"), st.integers(min_value=1, max_value=200))
def test_one_character_repeated_never_passes(character: str, times: int) -> None:
    assert estimated_entropy_bits(character * times) < MIN_PRODUCTION_SECRET_BITS


@given(printable, st.integers(min_value=2, max_value=50))
def test_a_short_fragment_repeated_never_passes(fragment: str, times: int) -> None:
    assert estimated_entropy_bits(fragment * times) < MIN_PRODUCTION_SECRET_BITS


@given(st.integers(min_value=32, max_value=94), st.integers(min_value=0, max_value=20))
def test_a_run_of_consecutive_characters_never_passes(length: int, start: int) -> None:
    run = "".join(chr(ord("!") + start + i) for i in range(length) if ord("!") + start + i < 127)
    assert estimated_entropy_bits(run) < MIN_PRODUCTION_SECRET_BITS


@given(st.text(min_size=1, max_size=100))
def test_no_estimate_exceeds_length_times_the_pool(secret: str) -> None:
    bound = len(secret) * max(1.0, character_pool(secret).bit_length())
    assert 0 <= estimated_entropy_bits(secret) <= pattern_bits(secret) <= bound
