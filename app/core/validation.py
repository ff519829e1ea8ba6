"""Pydantic's validation errors as one line of text that says what is wrong and where."""

from __future__ import annotations

from pydantic import ValidationError


def validation_problems(error: ValidationError, *, whole: str) -> str:
    """``"field.sub: message; …"``; a problem with no location is named ``whole``."""
    return "; ".join(
        f"{'.'.join(str(part) for part in problem['loc']) or whole}: {problem['msg']}"
        for problem in error.errors()
    )
