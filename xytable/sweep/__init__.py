"""Sweeps: many runs of one scenario, cached by content, on the local cores or on Ray, as one table."""
