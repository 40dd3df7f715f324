"""Missions, pure: the mission model and its item kinds (``items``), its file formats
(YAML v1, QGC .plan, WPL 110), geodesy and the MAVLink mission codec. Shared by the
vehicle and the ground station; no numba, no sockets."""
