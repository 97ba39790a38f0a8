"""The results store: `hil run --store` and `hil sweep --store` write run JSON, compact trace and .rrd
into folders keyed by firmware identity, scenario hash, offset and seed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hil import cli
from hil.results import scenario_hash
from hil.scenario_loader import load_scenario
from hil.store import TRACE_COLUMNS, entry_stem, load_runs, load_trace

E2E = Path(__file__).parent / "data" / "e2e"
REG = Path(__file__).parent / "data" / "regression"
SHORT = E2E / "short.yaml"


def hil(*args) -> int:
    return cli.main([str(a) for a in args])


def test_run_writes_json_trace_and_recording_under_the_identity_and_scenario_hash(tmp_path, capsys):
    store = tmp_path / "store"
    assert hil("run", SHORT, "--store", store) == 0
    [run_file] = store.rglob("*.json")
    [run] = json.loads(run_file.read_text())["runs"]
    fw = run["firmware"]
    h = scenario_hash(load_scenario(SHORT).scenario)
    assert run["scenario_hash"] == h and len(h) == 12
    assert run_file == store / fw["name"] / fw["version"] / fw["build_id"] / f"short-{h}" / "l125-s1.json"
    assert run_file.with_suffix(".rrd").stat().st_size > 0 and run["recording"] == str(run_file.with_suffix(".rrd"))
    assert run["trace"] == str(run_file.with_suffix(".npz"))
    assert not (tmp_path / "out").exists()  # the recording went into the store, not to out/
    trace = load_trace(run)
    assert {"phase", "progress_m", *TRACE_COLUMNS, "map_s_m", "mapping_error_m", "profile_v_mps"} <= set(trace)
    assert trace["t_s"].dtype == np.float32 and set(np.unique(trace["phase"])) == {1}  # the mapping lap only
    assert trace["map_s_m"].size == trace["mapping_error_m"].size > 100
    assert np.isclose(1e3 * trace["mapping_error_m"].mean(), run["metrics"]["mapping_error_mean_mm"], rtol=1e-5)
    assert "recording" in capsys.readouterr().out


def test_a_run_stored_again_replaces_itself_and_a_moved_store_still_finds_its_traces(tmp_path, capsys):
    store = tmp_path / "store"
    for _ in range(2):
        assert hil("run", SHORT, "--store", store, "--no-rerun") == 0
    assert len(list(store.rglob("*.json"))) == 1 and not list(store.rglob("*.rrd"))
    moved = tmp_path / "moved"
    store.rename(moved)
    [run] = load_runs(moved)
    assert Path(run["trace"]).parent.is_relative_to(moved) and load_trace(run) is not None


def test_scenario_hash_ignores_labels_offsets_and_seeds_but_not_the_firmware_config():
    base = load_scenario(SHORT).scenario
    relabelled = base.model_copy(update={"name": "other", "description": "x",
                                         "robot": base.robot.model_copy(update={"offset_mm": [50.0, 75.0]}),
                                         "run": base.run.model_copy(update={"seeds": 9})})
    assert scenario_hash(relabelled) == scenario_hash(base)
    sched = load_scenario(REG / "right-angle.yaml").scenario
    unsched = load_scenario(REG / "right-angle-unscheduled.yaml").scenario
    assert sched.name == unsched.name and scenario_hash(sched) != scenario_hash(unsched)


def test_entry_names_are_safe_path_parts():
    record = {"firmware": {"name": "my fw/x", "version": "1.0 beta", "build_id": "a:b"}, "scenario": "s t",
              "scenario_hash": "abc", "offset_mm": 62.5, "seed": 3}
    assert entry_stem(record) == Path("my_fw_x/1.0_beta/a_b/s_t-abc/l62.5-s3")
    # an identity of dots (a board's HELLO names it) must not climb out of the store
    dots = dict(record, firmware={"name": "..", "version": ".", "build_id": "../.."})
    assert entry_stem(dots) == Path("_../_./.._../s_t-abc/l62.5-s3")
    assert ".." not in entry_stem(dots).parts and "." not in entry_stem(dots).parts


@pytest.mark.parametrize("make", ["file", "empty"])
def test_bad_store_is_a_one_line_error(tmp_path, capsys, make):
    target = tmp_path / "thing"
    if make == "file":
        target.write_text("x")
        code = hil("run", SHORT, "--store", target)
    else:
        target.mkdir()
        code = hil("compare", target, target)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and str(target) in err and "Traceback" not in err
