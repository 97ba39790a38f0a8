"""The library logs through named loggers; the CLI shows their records as its own lines on stderr."""

from __future__ import annotations

import logging

from hil.cli import configure_logging


def test_library_records_are_the_cli_s_lines_on_stderr(capsys):
    configure_logging("emulate")
    configure_logging("emulate")  # main() may run more than once in a process: one line per record still
    logging.getLogger("hil.link.board").info("fault %s at sensor frame %d", "exit", 7)
    logging.getLogger("hil.targets.link").warning("serial:/dev/x: 900 Hz uses 90 % of the link")
    logging.getLogger("hil.link.board").debug("not shown")
    err = capsys.readouterr().err.splitlines()
    assert err == ["hil emulate: fault exit at sensor frame 7",
                   "hil: warning: serial:/dev/x: 900 Hz uses 90 % of the link"]


def test_the_link_budget_warning_is_a_log_record(caplog):
    from hil.link import budget
    from hil.targets.link import LinkTarget

    class Slow(LinkTarget):
        def max_rate_hz(self, cycle: budget.CycleBytes):
            return 1100.0, "a slow link"

    class Config:
        sensor_count, control_rate_hz = 10, 1000.0

    with caplog.at_level(logging.WARNING, logger="hil.targets.link"):
        Slow("slow:x", {})._check_budget(Config(), 0)
    [record] = caplog.records
    assert record.name == "hil.targets.link" and record.levelno == logging.WARNING
    assert record.getMessage().startswith("a slow link: 1000 Hz uses 91 % of the link")
