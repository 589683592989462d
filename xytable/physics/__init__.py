"""The plant: its numbers (:mod:`.params`), its friction laws, and the MJCF model."""
