"""The subcommands of ``hil``: one module each, and the one-line summary of each.

A command module defines ``register(subparsers)`` (adds its parser with ``help=SUMMARIES[name]``
and sets ``func``). The CLI imports only the module of the command it runs: ``hil --help`` lists
:data:`SUMMARIES` without importing any (as pip's ``commands_dict`` does), so a command's heavy
imports (numpy, pydantic, the models) cost nothing to the others.
"""

SUMMARIES = {
    "bench": "handshake, latency and scenarios against a board on a serial port or CAN bus",
    "budget": "mapping-error budget: the scenario with each error source off and alone",
    "compare": "compare two result files or store folders; exit 1 on a regression",
    "demo": "run the default scenario and the thesis experiments",
    "emulate": "serve the reference firmware on a serial port or CAN bus",
    "firmware": "build the C board firmware (host and QEMU STM32)",
    "fmu": "plant FMUs",
    "ports": "list serial ports",
    "report": "write a markdown report with plots of results",
    "run": "run a scenario against a target and judge its specs",
    "schema": "write the JSON Schema of scenario files",
    "sweep": "run a scenario over offsets × seeds, locally or on a Dask cluster",
    "track": "inspect track geometry",
    "tune": "tune the fast-lap settings per offset (Optuna), write a gains table",
    "validate": "check scenario files (exit 2 on any problem)",
}
