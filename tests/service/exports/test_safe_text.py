"""Export text cells never start a spreadsheet formula, on either database."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sqlalchemy import Engine, String, create_engine, literal, select

from app.core.db import get_engine
from app.exports.sql import FORMULA_STARTS, safe_text

# Text a database can hold (no NUL), with the formula starts made likely.
TEXTS = st.one_of(
    st.text(alphabet=st.characters(blacklist_characters="\x00"), max_size=30),
    st.builds(
        "".join,
        st.tuples(
            st.sampled_from(FORMULA_STARTS),
            st.text(alphabet=st.characters(blacklist_characters="\x00"), max_size=10),
        ),
    ),
)


@pytest.fixture(params=["sqlite", "postgres"])
def engine(request: pytest.FixtureRequest) -> Engine:
    if request.param == "sqlite":
        return create_engine("sqlite://")
    return get_engine(request.getfixturevalue("postgres_url"))


def neutralised(engine: Engine, text: str) -> str:
    with engine.connect() as connection:
        return connection.scalar(select(safe_text(literal(text, String()))))


def test_formula_payloads_are_defused(engine: Engine) -> None:
    for payload in ('=HYPERLINK("http://x")', "+1+1", "-2+3", "@SUM(A1)", "\t=1"):
        assert neutralised(engine, payload) == "'" + payload
    # A carriage return may also end the cell (a line break): what follows is defused too.
    assert neutralised(engine, "\r=1") == "'\r'=1"
    # After a separator, for spreadsheets that split on ';' (or ','), and after a quote.
    assert neutralised(engine, "Lymphoedema;=cmd|' /C calc'!A0;") == (
        "Lymphoedema;'=cmd|' /C calc'!A0;"
    )
    assert neutralised(engine, 'a,"@SUM(A1)') == "a,\"'@SUM(A1)"


def test_plain_text_is_kept(engine: Engine) -> None:
    assert neutralised(engine, "multilayer short-stretch") == "multilayer short-stretch"
    assert neutralised(engine, "") == ""


def test_no_text_cell_starts_a_formula(engine: Engine) -> None:
    @settings(max_examples=60)
    @given(text=TEXTS)
    def check(text: str) -> None:
        out = neutralised(engine, text)
        assert not out.startswith(FORMULA_STARTS)
        assert out.replace("'", "") == text.replace("'", "")  # only apostrophes are added

    check()
