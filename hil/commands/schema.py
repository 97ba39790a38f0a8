"""``hil schema [--out PATH] [--spec-table]``: write the JSON Schema of scenario files (or the specs' docs table)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.scenario import Scenario
from hil.spec_registry import docs_table

DRAFT = "https://json-schema.org/draft/2020-12/schema"
TITLE = "lf-hil scenario file"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("schema", help=SUMMARIES["schema"],
                                   description=__doc__.splitlines()[0])
    parser.add_argument("--out", metavar="PATH", help="file to write (default: stdout)")
    parser.add_argument("--spec-table", action="store_true",
                        help="instead, the markdown table of the registered specs (docs/scenario-format.md)")
    parser.set_defaults(func=run)


def json_schema() -> dict[str, Any]:
    """The JSON Schema generated from :class:`hil.scenario.Scenario`."""
    return {"$schema": DRAFT, **Scenario.model_json_schema(), "title": TITLE}


def render() -> str:
    """The schema as committed in ``hil/schema/scenario.schema.json``."""
    return json.dumps(json_schema(), indent=2, ensure_ascii=False) + "\n"


def run(args: argparse.Namespace) -> int:
    text = docs_table() + "\n" if args.spec_table else render()
    if args.out is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(args.out).write_text(text, encoding="utf-8")
    except OSError as err:
        raise HilError(f"{args.out}: cannot write: {err.strerror or err}") from None
    return 0
