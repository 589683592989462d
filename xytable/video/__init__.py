"""``xytable video``: runs filmed offscreen from their traces."""
