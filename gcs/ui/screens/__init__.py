"""Screens of the ground station."""
