"""Bulk closures of the two-fluid model: pure functions over fem_tfm.mathops (numpy and UFL)."""
