"""`autopilot` entry point: runs the MAVLink vehicle, or one of the offline subcommands.

    autopilot [run options]            the real-time MAVLink vehicle
    autopilot fly MISSION [options]    fly a mission offline, print metrics
    autopilot tune [options]           PSO tuning against ITAE
    autopilot step-response [options]  the tuning stages' step tests
    autopilot campaign FILE [options]  a grid of offline flights on Dask
    autopilot paper [options]          regenerate the paper's study and a report
"""

from __future__ import annotations

import sys

SUBCOMMANDS = {
    "fly": "autopilot.cli.fly",
    "tune": "autopilot.cli.tune",
    "step-response": "autopilot.cli.step_response",
    "campaign": "autopilot.cli.campaign",
    "paper": "autopilot.cli.paper",
    "run": "autopilot.cli.run",
}


def main(argv: list[str] | None = None) -> int:
    """Dispatch to a subcommand module's ``main(argv)``; no subcommand runs the vehicle."""
    import importlib

    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] in SUBCOMMANDS:
        module = importlib.import_module(SUBCOMMANDS[args[0]])
        return int(module.main(args[1:]) or 0)
    if args and args[0] in ("-h", "--help") and len(args) == 1:
        print(__doc__.strip())
        print("\n`autopilot run --help` lists the vehicle's options.")
        return 0
    module = importlib.import_module(SUBCOMMANDS["run"])
    return int(module.main(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
