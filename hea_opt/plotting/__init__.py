"""Figures.

Every function takes data and returns a matplotlib Figure; matplotlib is imported lazily.
"""
