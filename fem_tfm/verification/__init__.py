"""Verification: manufactured solutions with measured convergence rates."""
