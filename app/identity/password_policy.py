"""Which passwords are accepted (NIST SP 800-63B, section 3.1.1.2): long enough, no
composition rules, and refused when common, guessable or built from the account's address.

Guessability is zxcvbn's estimate (its bundled lists of common passwords, words and names,
keyboard patterns, sequences and repeats), fed with the account's own e-mail and name.
"""

from __future__ import annotations

import re

from zxcvbn import zxcvbn

from app.core.errors import UnprocessableError
from app.core.security import MIN_PASSWORD_LENGTH

MAX_PASSWORD_LENGTH = 1024
# zxcvbn's scores run 0-4; 3 is "safely unguessable" against an online attack with throttling
# and moderately against an offline one (about 10^8 guesses and more).
MIN_ZXCVBN_SCORE = 3
# zxcvbn's cost grows with the length; its estimate of a longer password is its first part's.
ZXCVBN_MAX_CHARS = 100
# A local part this short ("a@x.org") is no clue to an attacker, and would refuse too much.
MIN_LOCAL_PART = 3
EMAIL_SHAPE = re.compile(r"^[^@\s]+@[^@\s]+\.[^@\s]+$")


class WeakPasswordError(UnprocessableError, status_code=422, code="weak_password"):
    """The new password is refused by the password policy; ``message`` says why."""


def password_problem(password: str, *, email: str, name: str = "") -> str | None:
    """Why ``password`` may not be the password of the account ``email``, or None."""
    if len(password) < MIN_PASSWORD_LENGTH:
        return f"Use at least {MIN_PASSWORD_LENGTH} characters (a few words make a good one)."
    if len(password) > MAX_PASSWORD_LENGTH:
        return f"Use at most {MAX_PASSWORD_LENGTH} characters."
    local_part = email.strip().lower().split("@", 1)[0]
    if len(local_part) >= MIN_LOCAL_PART and local_part in password.lower():
        return "The password must not contain your e-mail address or its name part."
    # A failed log-in's audit row keeps what was typed as the e-mail when it has the shape of
    # an address: no password may have that shape, so none can end up there.
    if EMAIL_SHAPE.match(password.strip()):
        return "The password must not have the form of an e-mail address."
    hints = [email, local_part, *name.split()]
    if zxcvbn(password[:ZXCVBN_MAX_CHARS], user_inputs=hints)["score"] < MIN_ZXCVBN_SCORE:
        return (
            "This password is too common or too easy to guess (a word with digits, a name, "
            "a sequence or a repeat); choose a longer one, e.g. several unrelated words."
        )
    return None


def check_password(password: str, *, email: str, name: str = "") -> None:
    """Raise WeakPasswordError with the reason when the policy refuses ``password``."""
    problem = password_problem(password, email=email, name=name)
    if problem is not None:
        raise WeakPasswordError(problem)
