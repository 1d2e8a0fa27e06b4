"""Figures (matplotlib, Agg backend); kept out of the core."""
