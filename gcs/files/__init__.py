"""The ground station's files and plans: telemetry logs (.tlog), the flight rebuilt from
one, and the mission plan as the GCS uploads and flies it."""
