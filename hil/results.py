"""Result files: ``{"runs": [...]}`` written atomically (see ``docs/results.md``).

A file is written to a temporary sibling and renamed into place, so a reader
never sees half a file; an interrupted batch is written with
``"complete": false`` and the runs that finished.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

RESULTS_FORMAT_VERSION = 1


def _clean(value):
    """JSON-safe: NaN/inf → null, numpy scalars → Python numbers."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_record(outcome, verdicts, metrics, recording: Path | None) -> dict:
    """The result record of one run (fields documented in docs/results.md)."""
    plan = outcome.plan
    trace = outcome.trace
    steps = len(trace)
    sim_time = float(trace.truth["t_s"][-1]) if steps else 0.0
    return _clean({
        "scenario": plan.loaded.scenario.name,
        "scenario_file": str(plan.loaded.path),
        "target": plan.target,
        "firmware": {"name": outcome.identity.name, "version": outcome.identity.version,
                     "build_id": outcome.identity.build_id},
        "seed": plan.seed,
        "offset_mm": plan.offset_mm,
        "completed": outcome.completed,
        "passed": outcome.completed and all(v.passed for v in verdicts),
        "laps": [{"phase": lap.phase, "completed": lap.completed, "stop_reason": lap.stop_reason,
                  "time_s": lap.time_s, "steps": lap.steps} for lap in outcome.laps],
        "specs": [v.as_dict() for v in verdicts],
        "metrics": metrics,
        "timing": {"sim_time_s": sim_time, "wall_time_s": outcome.wall_time_s, "steps": steps,
                   "real_time_factor": sim_time / outcome.wall_time_s if outcome.wall_time_s > 0 else None},
        "recording": str(recording) if recording else None,
    })


def write_results(path: Path, runs: list[dict], complete: bool) -> None:
    """Write ``{"runs": [...]}`` atomically (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"format_version": RESULTS_FORMAT_VERSION, "complete": complete, "runs": runs}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
