"""The results store: every run's record, compact trace and recording, keyed by firmware and scenario.

Layout (``docs/regression.md``)::

    STORE/<firmware name>/<version>/<build_id>/<scenario name>-<scenario hash>/
        l<offset>-s<seed>.json   a results file of this one run
        l<offset>-s<seed>.npz    the compact trace (see ``TRACE_COLUMNS``)
        l<offset>-s<seed>.rrd    the Rerun recording (unless recordings are off)

A run written again (same firmware, scenario content, offset and seed) replaces the old one.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from hil.errors import HilError
from hil.results import read_results, write_results

# npz key → ground-truth column of the trace; SI units, driven laps only (no calibration steps)
TRACE_COLUMNS = {"t_s": "t_s", "x_m": "x", "y_m": "y", "v_mps": "v", "omega_radps": "omega",
                 "bar_lateral_m": "bar_lateral_m"}
_SAFE = re.compile(r"[^A-Za-z0-9_.+-]+")


def _safe(text: str) -> str:
    """One folder name from any text (a board's HELLO supplies some): no separators, never "." or ".."."""
    part = _SAFE.sub("_", str(text)) or "_"
    return "_" + part if set(part) == {"."} else part


def check_store(path: Path | None) -> None:
    """Fail before any run (one line) when the store cannot be a folder."""
    if path is not None and path.exists() and not path.is_dir():
        raise HilError(f"--store: '{path}' is not a folder")


def entry_stem(record: dict) -> Path:
    """Path of a run's files inside the store, without suffix."""
    fw = record["firmware"]
    scenario = f"{_safe(record['scenario'])}-{record['scenario_hash']}"
    return (Path(_safe(fw["name"])) / _safe(fw["version"]) / _safe(fw["build_id"]) / scenario
            / f"l{record['offset_mm']:g}-s{record['seed']}")


def compact_trace(report) -> dict[str, np.ndarray]:
    """The columns a report plots: truth along the driven laps and the map/profile curves (float32)."""
    trace, ev = report.outcome.trace, report.evaluation
    driven = trace.phase > 0
    cols = {"phase": trace.phase[driven], "progress_m": trace.progress_m[driven]}
    cols |= {key: trace.truth[name][driven] for key, name in TRACE_COLUMNS.items()}
    empty = np.zeros(0)
    cols["map_s_m"] = ev.map_s if ev.map_s is not None else empty
    cols["mapping_error_m"] = ev.mapping_error if ev.mapping_error is not None else empty
    cols["shape_error_m"] = ev.shape_error if ev.shape_error is not None else empty
    cols["map_true_s_m"] = ev.map_true_s if ev.map_true_s is not None else empty  # finding 5
    cols["corner_s_m"] = ev.corner_s  # right angles (thesis 5.1 figure)
    profile = ev.profile or {}
    cols["profile_s_m"] = profile.get("s", empty)
    cols["profile_v_mps"] = profile.get("v", empty)
    return {k: (v.astype(np.float32) if v.dtype.kind == "f" else v) for k, v in cols.items()}


def save(report, store: Path, rerun: bool = True) -> Path:
    """Write a judged run into ``store``; returns its ``.json``. ``report.record`` gets the paths."""
    from hil.api import record_run

    stem = Path(store) / entry_stem(report.record)
    try:
        stem.parent.mkdir(parents=True, exist_ok=True)
        if rerun:
            record_run(report, stem.with_suffix(".rrd"))
        trace_path = stem.with_suffix(".npz")
        arrays: dict[str, Any] = compact_trace(report)
        np.savez_compressed(trace_path, **arrays)
        report.record["trace"] = str(trace_path)
        write_results(stem.with_suffix(".json"), [report.record], complete=True)
    except OSError as err:
        raise HilError(f"--store: cannot write '{stem.parent}': {err.strerror or err}") from None
    return stem.with_suffix(".json")


def load_runs(path: Path) -> list[dict]:
    """The runs of a results file, or of every run file under a store folder (sorted by path).

    Each run found in a store gets its ``trace`` set to the ``.npz`` beside it, so a
    store can be moved or copied.
    """
    path = Path(path)
    if not path.exists():
        raise HilError(f"{path}: no such results file or store folder")
    if path.is_file():
        return read_results(path)
    runs = []
    for run_file in sorted(path.rglob("*.json")):
        for run in read_results(run_file):
            npz = run_file.with_suffix(".npz")
            run["trace"] = str(npz) if npz.is_file() else None
            runs.append(run)
    if not runs:
        raise HilError(f"{path}: no run files (*.json) in this folder")
    return runs


def load_trace(record: dict) -> dict[str, np.ndarray] | None:
    """The compact trace of a run, or None when it has none."""
    path = record.get("trace")
    if not path or not Path(path).is_file():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
