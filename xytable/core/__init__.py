"""The lowest layer: how a law is declared, and the words of the context it is given."""
