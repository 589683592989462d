"""Runs: the API (:func:`.run.run`), the plant comparison, and the circular test's simulated passes."""
