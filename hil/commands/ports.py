"""``hil ports``: the serial ports this machine sees (pyserial), for ``--target serial:PORT``."""

from __future__ import annotations

import argparse

from hil.commands import SUMMARIES


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("ports", help=SUMMARIES["ports"], description=__doc__.splitlines()[0])
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hil.extras import require

    comports = require("serial.tools.list_ports", "serial", "hil ports").comports

    ports = sorted(comports(), key=lambda p: p.device)
    for port in ports:
        print(f"{port.device}\t{port.description}\t{port.hwid}")
    if not ports:
        print("no serial ports found (ptys from socat are not listed: use their /dev/pts/N path)")
    return 0
