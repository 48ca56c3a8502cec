"""Reproduction of the thesis' reported numbers (SPEC section 7)."""
