"""The ground station: a Textual app and headless commands that fly the simulated vehicle
over MAVLink only. Layers, top down (pyproject.toml's import contracts hold them):
``gcs.cli`` (entry points), ``gcs.ui`` (the app), ``gcs.link`` (the link to the vehicles),
``gcs.protocol`` (I/O-free MAVLink clients), ``gcs.files`` (tlogs, flight logs, the
uploaded plan)."""
