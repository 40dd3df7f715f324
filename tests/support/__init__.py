"""Helpers shared by the test modules: scripted ground stations and vehicles, fakes and
fake clocks, real `autopilot` processes, lossy relays, fuzzers and the sample missions
and constants they use.  Test modules import their helpers from here (fixtures several
modules use are in ``tests/conftest.py``), never from one another."""
