"""Log-in, sessions and the role checks every route declares."""
