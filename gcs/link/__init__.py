"""The ground station's link to its vehicles: the interfaces the app and the headless
commands use (``gcs.link.interface``: ``GroundLink``, ``FleetControl``), the link to one
vehicle (``vehicle_link``, with its parts ``vehicle_commands`` and ``vehicle_transfers``),
the fleet link over one transport (``fleet_link``), the stepping thread and the events
listeners get."""
