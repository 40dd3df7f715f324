"""Widgets of the ground station; each owns the Message classes it is fed with."""
