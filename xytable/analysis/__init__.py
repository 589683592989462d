"""Metrics of a run's trace: tracking, contour error on any path, and the circle's and steps' own figures."""
