"""The ground station's I/O-free MAVLink clients: commands with ACK tracking, parameters,
mission transfers, STATUSTEXT reassembly, the guided-leg runner, controller selection
and the vehicle's state. They take decoded messages and times, and return the messages
to send; the link (``gcs.link``) does the sending."""
