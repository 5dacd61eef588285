"""Linearised stability margins of every run (python-control)."""
