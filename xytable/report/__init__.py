"""Outputs: figures, run directories written all or nothing, and the paper's Section IV."""
