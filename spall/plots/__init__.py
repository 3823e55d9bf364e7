"""Figures (matplotlib, Agg). The reporting layer: no algorithm imports this package."""
