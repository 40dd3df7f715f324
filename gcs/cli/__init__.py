"""The ground station's entry points: the `gcs` command (the app, or a headless
subcommand for one vehicle or a fleet) and `tricopter-sim` (vehicle and app together)."""
