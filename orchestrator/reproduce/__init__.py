"""Reproduction of the thesis' reported numbers (docs/thesis.md)."""
