"""Visits: when a limb was measured, and the treatment given since the previous visit."""
