"""The ``hil`` command line: every module in ``hil.commands`` is one subcommand.

Each command module defines ``register(subparsers)`` (adds its parser and sets
``func``); only the module of the command being run is imported (``hil.commands.SUMMARIES``
lists the others for ``--help``). Exit codes: 0 success / all specs pass, 1 a spec failed, 2 bad input, 130 interrupted
(Ctrl-C or SIGTERM: results so far are written, marked incomplete).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
from typing import NoReturn

from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.safe_read import visible

LOGGERS = ("hil", "device_models", "firmware_ref")  # the library's named loggers (logging.getLogger(__name__))


class _StderrLines(logging.Handler):
    """The library's log records as the CLI's own lines on stderr: ``hil: warning: …``, ``hil emulate: …``.

    Writes to the ``sys.stderr`` of the moment (a test's capture too); INFO lines carry the command's name.
    """

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.command: str | None = None

    def format(self, record: logging.LogRecord) -> str:
        text = visible(record.getMessage())
        if record.levelno >= logging.WARNING:
            return f"hil: {record.levelname.lower()}: {text}"
        return f"hil {self.command}: {text}" if self.command else f"hil: {text}"

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:
            self.handleError(record)


_HANDLER = _StderrLines()


def configure_logging(command: str | None) -> None:
    """Route the library's loggers to stderr (once per process, however often ``main`` runs)."""
    _HANDLER.command = command
    for name in LOGGERS:
        logger = logging.getLogger(name)
        if _HANDLER not in logger.handlers:
            logger.addHandler(_HANDLER)
        if logger.level == logging.NOTSET or logger.level > logging.INFO:
            logger.setLevel(logging.INFO)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser for ``argv``: the command it names is registered in full, the others by name and summary."""
    parser = _Parser(prog="hil", description="Hardware-in-the-loop test rig for line-follower robots.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    chosen = _command_of(sys.argv[1:] if argv is None else argv)
    for name, summary in sorted(SUMMARIES.items()):
        if name == chosen:
            importlib.import_module(f"hil.commands.{name}").register(sub)
        else:
            sub.add_parser(name, help=summary)
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The command ``argv`` names: its first argument, unless that is an option (``hil --help``)."""
    return argv[0] if argv and argv[0] in SUMMARIES else None


def _terminate(signum, frame) -> None:
    """SIGTERM (a CI job's timeout, ``kill``) stops a command as Ctrl-C does, through every cleanup path."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
    try:  # Ctrl-C while the command modules import (the first second) is an interruption too
        configure_logging(None)
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        configure_logging(args.command)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except HilError as err:
        print(f"hil: error: {_lines(err)}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("hil: interrupted", file=sys.stderr)
        return 130
    except OSError as err:  # a file or device the commands do not check themselves: one line, not a traceback
        print(f"hil: error: {visible(str(err))}", file=sys.stderr)
        return 2
    except RecursionError:  # last line of defence: input nested beyond what a check bounds
        print("hil: error: input nested too deeply", file=sys.stderr)
        return 2
    except MemoryError:
        print("hil: error: out of memory (the input asks for more work than this machine can hold)", file=sys.stderr)
        return 2


def _lines(err: HilError) -> str:
    """The message with control characters escaped; a scenario's problems one per line."""
    problems = getattr(err, "problems", None)  # ScenarioError: each problem is one escaped line already
    if problems is not None:
        return "\n".join(map(str, problems))
    return visible(str(err))


if __name__ == "__main__":
    sys.exit(main())
