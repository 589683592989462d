"""The engines: the step (written once), its context, and the Python and compiled engines that run it."""
