"""Analysis runs: one estimation of a recording, its status, progress and result."""
