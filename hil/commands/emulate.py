"""``hil emulate --port PORT | --can INTERFACE:CHANNEL | --target SPEC``: the reference firmware as a board on a wire.

Runs ``firmware_ref`` behind the protocol (docs/protocol.md) until the port goes
away or Ctrl-C, so the serial and CAN targets are tested against a real process.
``--fault KIND@FRAME`` injects a fault at a sensor frame (see ``hil.link.board``).
"""

from __future__ import annotations

import argparse
import sys

from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.link.board import FAULT_KINDS, BoardServer, Fault
from hil.link.transport import CanTransport, SerialTransport, Transport
from hil.targets import make_target
from hil.targets.can import CAN_REPLY_ID, CAN_REQUEST_ID
from hil.targets.link import LinkTarget


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("emulate", help=SUMMARIES["emulate"],
                                   description=__doc__.splitlines()[0])
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="serial port or pty (the board's end)")
    where.add_argument("--can", metavar="INTERFACE:CHANNEL", help="python-can bus, e.g. udp_multicast:239.0.0.1")
    where.add_argument("--target", metavar="SPEC", help="the board's end of any wire target of the registry")
    parser.add_argument("--baud", type=int, default=115200, help="serial baud rate (default 115200)")
    parser.add_argument("--pace", action="store_true", help="hold each write for its time on a line of --baud")
    parser.add_argument("--fd", action="store_true", help="CAN FD frames (64 B)")
    parser.add_argument("--fault", action="append", default=[], metavar="KIND@FRAME",
                        help=f"inject a fault at a sensor frame: {', '.join(FAULT_KINDS)} (delay@FRAME:MS)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the garbage-bytes fault")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    faults = [Fault.parse(text) for text in args.fault]
    transport: Transport
    if args.port:
        transport = SerialTransport(args.port, args.baud, args.pace)
    elif args.can:
        interface, _, channel = args.can.partition(":")
        transport = CanTransport(interface, channel, tx_id=CAN_REPLY_ID, rx_id=CAN_REQUEST_ID, fd=args.fd)
    else:
        wire = make_target(args.target)
        if not isinstance(wire, LinkTarget):
            raise HilError(f"--target {args.target}: hil emulate serves a wire target (serial, can, a plugin's)")
        transport = wire.open_board_transport()
    server = BoardServer(transport, faults=faults, seed=args.seed)
    hello = server.hello()
    plan = ", ".join(f"{f.kind}@{f.frame}" for f in faults) or "none"
    print(f"hil emulate: {hello.name} {hello.version} on {transport.name} (faults: {plan})", file=sys.stderr,
          flush=True)
    server.boot()
    try:
        why = server.serve()
    finally:
        transport.close()
    print(f"hil emulate: stopped ({why}) after {server.sensor_frames} sensor frames", file=sys.stderr)
    return 0
