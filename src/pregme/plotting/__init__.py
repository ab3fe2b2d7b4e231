"""Figures of the paper's kinds from stored trial series (matplotlib, Agg canvas): see :mod:`pregme.plotting.figures`."""
