"""pytest plugin (``pytest11`` entry point ``hil``): scenario files as test items.

Scenario files under the folders given by ``--hil-scenarios`` (or the ini option
``hil_scenarios``) become one item per offset × seed × target and, for a scenario of
several seeds with ``run.min_pass_rate`` below 1 or under ``--hil-baseline``, one
``l<offset>-seeds-<target>`` item per offset × target that judges the seeds together
(the pass rate; the comparison with the baseline over seeds). Options:
``--hil-target`` (repeatable, default ``ref``), ``--hil-rerun-dir`` (write one
``.rrd`` per item), ``--hil-results`` (a results file of every item, also under
pytest-xdist), ``--hil-baseline`` (fail the items that regress against stored runs,
rules from ``--hil-tolerances``). The ``hil_run`` fixture runs a scenario from a Python test.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
from pathlib import Path

import pytest

from hil.errors import HilError

_RECORD_KEY = "hil_record"
_NO_BASELINE_KEY = "hil_no_baseline"
_WARNING_KEY = "hil_warning"
_BASELINE = pytest.StashKey[tuple]()  # (runs by (scenario, offset) and seed, tolerances, source)
_SEED_CACHE = pytest.StashKey[Path]()  # the session's records of seed items, shared with xdist workers


def pytest_addoption(parser) -> None:
    group = parser.getgroup("hil", "line-follower HIL rig")
    group.addoption("--hil-scenarios", action="append", default=None, metavar="DIR",
                    help="collect scenario YAML files under DIR as test items")
    group.addoption("--hil-target", action="append", default=None, metavar="TARGET",
                    help="target(s) to run scenario items against (default: ref)")
    group.addoption("--hil-rerun-dir", default=None, metavar="DIR", help="write a .rrd per scenario item")
    group.addoption("--hil-results", default=None, metavar="FILE", help="write a results file of all items")
    group.addoption("--hil-baseline", default=None, metavar="DIR",
                    help="fail the items that regress against the runs in DIR (a results store or results file)")
    group.addoption("--hil-tolerances", default=None, metavar="FILE",
                    help="tolerance rules for --hil-baseline (default: the shipped hil/tolerances.yaml)")
    parser.addini("hil_scenarios", "folders of scenario files to collect", type="paths", default=[])


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "hil: a scenario run of the HIL rig")
    _collect_scenario_dirs(config)
    if not hasattr(config, "workerinput"):
        _check_options(config)
    if config.getoption("hil_results") and not hasattr(config, "workerinput"):
        config.pluginmanager.register(_ResultsWriter(config), "hil-results-writer")
    if config.getoption("hil_baseline"):
        config.stash[_BASELINE] = _load_baseline(config)
    if hasattr(config, "workerinput"):
        config.stash[_SEED_CACHE] = Path(config.workerinput["hil_seed_cache"])
    else:
        config.stash[_SEED_CACHE] = Path(tempfile.mkdtemp(prefix="hil-seeds-"))


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node) -> None:
    """pytest-xdist: every worker writes and reads the seed records in the controller's folder."""
    node.workerinput["hil_seed_cache"] = str(node.config.stash[_SEED_CACHE])


def pytest_unconfigure(config) -> None:
    if not hasattr(config, "workerinput") and _SEED_CACHE in config.stash:
        shutil.rmtree(config.stash[_SEED_CACHE], ignore_errors=True)


def _check_options(config) -> None:
    """Bad --hil-target, --hil-results or --hil-rerun-dir is a usage error before any item runs."""
    from hil.output_paths import RESULTS_HEAD, check_folder, check_output
    from hil.targets import make_target

    base = Path(config.invocation_params.dir)
    try:
        for target in config.getoption("hil_target") or ():
            try:
                make_target(target).close()
            except HilError as err:
                text = str(err).removeprefix("--target: ").removeprefix(f"--target {target}: ")
                raise HilError(f"--hil-target {target}: {text}") from None
        if config.getoption("hil_results"):
            check_output("--hil-results", base / config.getoption("hil_results"), RESULTS_HEAD)
        if config.getoption("hil_rerun_dir"):
            rerun_dir = base / config.getoption("hil_rerun_dir")
            if rerun_dir.exists() and not rerun_dir.is_dir():
                raise HilError(f"--hil-rerun-dir: '{rerun_dir}' is not a folder")
            check_folder("--hil-rerun-dir", rerun_dir)
    except HilError as err:
        raise pytest.UsageError(str(err)) from None


def _load_baseline(config) -> tuple:
    """The baseline runs by (scenario, offset) and seed, and the tolerance rules; bad input is a usage error."""
    from hil.compare import group_runs, load_tolerances
    from hil.store import load_runs

    base = Path(config.invocation_params.dir)
    source = base / config.getoption("hil_baseline")
    tolerances = config.getoption("hil_tolerances")
    try:
        runs = group_runs(load_runs(source), f"--hil-baseline {source}")
        return runs, load_tolerances(base / tolerances if tolerances else None), source
    except HilError as err:
        raise pytest.UsageError(str(err)) from None


def _baseline_regressions(item, records: list[dict]) -> list[str]:
    """Lines naming what regressed against the baseline runs of the same scenario and offset, compared
    over seeds as ``hil compare`` does (none without a baseline)."""
    from hil.compare import compare_group, firmware_text

    groups, tolerances, source = item.config.stash[_BASELINE]
    key = (records[0]["scenario"], float(records[0]["offset_mm"]))
    base = groups.get(key, {})
    group = compare_group(key, base, {int(r["seed"]): r for r in records}, tolerances)
    if not group.statistical and not group.common_seeds:
        item.user_properties.append((_NO_BASELINE_KEY, item.nodeid))
        return []
    item.user_properties += [(_WARNING_KEY, w) for w in group.warnings]
    if not group.regressions:
        return []
    return [f"regressed against the baseline in {source} ({firmware_text(next(iter(base.values())))}; "
            f"{group.samples_text()}):", *(f"  {r.describe()}" for r in group.regressions)]


def _call_properties(terminalreporter, wanted: str) -> list[str]:
    return [value for reports in terminalreporter.stats.values() for rep in reports
            if getattr(rep, "when", None) == "call"
            for key, value in getattr(rep, "user_properties", ()) if key == wanted]


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    if not config.getoption("hil_baseline") or hasattr(config, "workerinput"):
        return
    missing = _call_properties(terminalreporter, _NO_BASELINE_KEY)
    if missing:
        terminalreporter.write_sep("-", f"hil: {len(missing)} item(s) without a baseline run (not compared)")
        for nodeid in sorted(missing):
            terminalreporter.write_line(f"no baseline: {nodeid}")
    for warning in sorted(set(_call_properties(terminalreporter, _WARNING_KEY))):
        terminalreporter.write_line(f"hil: warning: {warning}")


def _scenario_dirs(config) -> list[Path]:
    cli = config.getoption("hil_scenarios")
    dirs = [Path(d) for d in cli] if cli else list(config.getini("hil_scenarios"))
    return [d.resolve() for d in dirs]


def _collect_scenario_dirs(config) -> None:
    """Make pytest visit the scenario folders even when they lie outside its arguments/testpaths.

    Folders given with ``--hil-scenarios`` always are; the ini folders only when no
    explicit test paths were given (``pytest tests/test_x.py`` runs just that file).
    """
    if not config.getoption("hil_scenarios") and config.args_source == pytest.Config.ArgsSource.ARGS:
        return
    base = Path(config.invocation_params.dir)
    covered = [(base / arg.split("::")[0]).resolve() for arg in config.args]
    for folder in _scenario_dirs(config):
        if not any(folder.is_relative_to(c) for c in covered):
            config.args.append(str(folder))
            covered.append(folder)


def pytest_collect_file(parent, file_path: Path):
    if file_path.suffix not in (".yaml", ".yml"):
        return None
    dirs = _scenario_dirs(parent.config)
    if any(file_path.resolve().is_relative_to(d) for d in dirs):
        return ScenarioFile.from_parent(parent, path=file_path)
    return None


class ScenarioFile(pytest.File):
    def collect(self):
        from hil.runner import expand_runs
        from hil.scenario_loader import check_file

        try:
            loaded = check_file(self.path)
        except HilError as err:
            raise self.CollectError(str(err)) from None
        if loaded is None:
            return  # a base file of shared defaults, not a test
        targets = self.config.getoption("hil_target") or ["ref"]
        run = loaded.scenario.run
        several = len(run.seed_list) > 1 and (run.min_pass_rate < 1 or _BASELINE in self.config.stash)
        for target in targets:
            for offset in loaded.scenario.robot.offsets_mm:
                plans = expand_runs(loaded, target, [offset])
                names = [f"l{plan.offset_mm:g}-s{plan.seed}-{target}" for plan in plans]
                for plan, name in zip(plans, names):
                    yield ScenarioItem.from_parent(self, name=name, plan=plan, judged_together=several)
                if several:
                    yield ScenarioSeedsItem.from_parent(self, name=f"l{offset:g}-seeds-{target}",
                                                        seeds=list(zip(plans, names)))


class ScenarioFailure(Exception):
    """A scenario item whose verdicts failed."""


def _cached_record(config, nodeid: str) -> Path:
    """Where the seed item ``nodeid`` leaves its record for the item that judges its seeds together."""
    return config.stash[_SEED_CACHE] / (hashlib.sha256(nodeid.encode()).hexdigest()[:24] + ".json")


class ScenarioItem(pytest.Item):
    """One run: a scenario at one offset and seed against one target.

    ``judged_together``: a ``-seeds-`` item judges this seed with the others of its offset; it
    compares them with the baseline, and a failing seed is an expected failure when
    ``run.min_pass_rate`` < 1 (the ``-seeds-`` item fails if too many seeds do).
    """

    fixturenames: tuple[str, ...] = ()  # other plugins read it from every item (labgrid's, of the lab extra)

    def __init__(self, *, plan, judged_together: bool = False, **kwargs) -> None:
        super().__init__(**kwargs)
        self.plan = plan
        self.judged_together = judged_together
        self.add_marker("hil")

    def runtest(self) -> None:
        from hil.api import run_plan
        from hil.results import write_results

        rerun_dir = self.config.getoption("hil_rerun_dir")
        recording = None
        if rerun_dir:
            safe = self.nodeid.replace("/", "_").replace("::", "__")
            recording = Path(rerun_dir) / f"{safe}.rrd"
        report = run_plan(self.plan, recording)
        self.user_properties.append((_RECORD_KEY, json.dumps(report.record)))
        if self.judged_together:
            write_results(_cached_record(self.config, self.nodeid), [report.record], complete=True)
        lines = [v.describe() for v in report.failures]
        if not report.outcome.completed:
            lines.insert(0, f"run did not complete: {[lap.stop_reason for lap in report.outcome.laps]}")
        if lines:  # what was not judged, beside what failed
            lines += [v.describe() for v in report.not_applicable]
        if lines and self.judged_together and self.plan.loaded.scenario.run.min_pass_rate < 1:
            pytest.xfail(f"seed {self.plan.seed} failed ({'; '.join(lines)}); run.min_pass_rate "
                         f"{self.plan.loaded.scenario.run.min_pass_rate:g} judges the seeds together")
        if _BASELINE in self.config.stash and not self.judged_together:
            lines += _baseline_regressions(self, [report.record])
        if lines:
            if recording:
                lines.append(f"recording: {recording}")
            raise ScenarioFailure("\n".join(lines))

    def repr_failure(self, excinfo):
        if isinstance(excinfo.value, (ScenarioFailure, HilError)):
            return f"{self.plan.label} failed:\n{excinfo.value}"
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, 0, f"scenario {self.plan.label}"


class ScenarioSeedsItem(pytest.Item):
    """The seeds of one (scenario, offset, target) judged together: the pass rate against
    ``run.min_pass_rate`` and, with ``--hil-baseline``, the comparison over seeds.

    It reads each seed's record from its seed item (on any xdist worker); a seed whose item has
    not finished (or was deselected) it runs itself: runs are deterministic, so the record is the same.
    """

    fixturenames: tuple[str, ...] = ()  # as ScenarioItem's

    def __init__(self, *, seeds, **kwargs) -> None:
        super().__init__(**kwargs)
        self.seeds = seeds  # (plan, seed item name)
        self.add_marker("hil")

    def _record(self, plan, name: str) -> dict:
        from hil.api import run_plan
        from hil.results import read_results

        parent = self.parent.nodeid if self.parent is not None else ""
        cached = _cached_record(self.config, f"{parent}::{name}")
        if cached.is_file():
            return read_results(cached)[0]
        return run_plan(plan).record

    def runtest(self) -> None:
        from hil.pass_rate import judge_seeds

        records = [self._record(plan, name) for plan, name in self.seeds]
        loaded = self.seeds[0][0].loaded
        [verdict] = judge_seeds(records, loaded.scenario.run.min_pass_rate)
        lines = [] if verdict.ok else [f"{loaded.scenario.name} {verdict.describe()}"]
        if _BASELINE in self.config.stash:
            lines += _baseline_regressions(self, records)
        if lines:
            raise ScenarioFailure("\n".join(lines))

    def repr_failure(self, excinfo):
        if isinstance(excinfo.value, (ScenarioFailure, HilError)):
            return f"{self.name} failed:\n{excinfo.value}"
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, 0, f"seeds of {self.name}"


class _ResultsWriter:
    """Collects the result records of one session on the controller (records come back from
    pytest-xdist workers in the reports' ``user_properties``) and writes ``--hil-results``.

    One per config, so that two sessions in one process (``pytest.main`` twice, pytester
    inline runs) never mix their runs.
    """

    def __init__(self, config) -> None:
        self.path = Path(config.invocation_params.dir, config.getoption("hil_results"))  # tests may chdir
        self.records: list[dict] = []

    def pytest_runtest_logreport(self, report) -> None:
        if report.when != "call":
            return
        for key, value in getattr(report, "user_properties", ()):
            if key == _RECORD_KEY:
                self.records.append(json.loads(value))

    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session, exitstatus) -> None:
        from hil.results import write_results

        complete = (exitstatus not in (pytest.ExitCode.INTERRUPTED, pytest.ExitCode.INTERNAL_ERROR)
                    and not session.shouldstop and not session.shouldfail)
        write_results(self.path, self.records, complete=complete)


@pytest.fixture
def hil_run():
    """Run a scenario from a test: ``hil_run(path, offset_mm=None, seed=None, target="ref")`` → ``RunReport``.

    One run: the scenario's first offset and first seed unless given (checked like ``hil run``'s
    ``--offset`` and ``--seed``). The report holds the verdicts, the metrics and ``report.outcome.trace``.
    """
    from hil.api import run_plan
    from hil.runner import check_offsets, check_seed, expand_runs
    from hil.scenario_loader import load_scenario

    def run(path, offset_mm: float | None = None, seed: int | None = None, target: str = "ref", recording=None):
        loaded = load_scenario(Path(path))
        if offset_mm is not None:
            check_offsets(loaded, [offset_mm], "hil_run offset_mm")
        if seed is not None:
            check_seed(seed, "hil_run seed")
        plan = expand_runs(loaded, target, None if offset_mm is None else [offset_mm],
                           None if seed is None else [seed])[0]
        return run_plan(plan, recording)

    return run
