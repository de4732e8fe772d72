"""A physically simulated robot vacuum (pymunk)."""
