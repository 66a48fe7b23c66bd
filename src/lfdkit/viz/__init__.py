"""Figures and videos. Matplotlib runs with the non-interactive Agg backend."""
