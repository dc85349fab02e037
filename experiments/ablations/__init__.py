"""Ablations that pick defaults (scripts that print a table; they compute, unlike the figure modules)."""
