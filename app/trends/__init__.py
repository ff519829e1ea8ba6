"""A patient's course: μ and k per visit and limb against the baseline visit."""
