"""Responders and civilians: one SimPy process each, acting on their own belief."""
