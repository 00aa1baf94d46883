"""Reproductions of the paper's studies as functions that write figures and numbers."""
