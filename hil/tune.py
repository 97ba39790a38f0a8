"""Per-offset tuning of the reference firmware's fast-lap settings with Optuna (``hil tune``).

The thesis's finding 3: gains tuned at one offset do not suit the fast lap at another. For each
offset a study (TPE sampler, median pruner) searches ``SEARCH_SPACE``. A trial is the scenario at
that offset with the trial's settings, run seed after seed on the process pool or Dask cluster of
``hil sweep`` (``hil.sweep.run_jobs``), a batch of trials at a time:

- a run with a failed spec fails its trial (``TrialState.FAIL``) and the trial runs no more seeds;
- after each seed the mean lap time so far is reported, and the pruner stops a trial whose mean is
  worse than the median of the trials before it at that seed (a hopeless trial);
- a trial that passes on every seed scores its mean lap time; the lowest wins.

The first trial of a study is the scenario's own settings (the "before"). Studies live in an Optuna
journal file, so a run that was stopped resumes where it was (``--trials`` counts them all).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from hil.runner import RunPlan
from hil.scenario import TUNED_GAINS
from hil.scenario_loader import LoadedScenario
from hil.sweep import Job, SweepInterrupted, run_jobs

# name → (low, high, log scale): around the defaults, inside the fields' physical ranges
SEARCH_SPACE = {
    "line_kp": (2.0, 30.0, True),
    "line_kd": (0.0, 0.4, False),
    "corner_accel_mps2": (2.0, 8.0, False),
    "max_accel_mps2": (1.5, 3.5, False),
    "turn_rate_fraction": (0.4, 0.95, False),
}
assert set(SEARCH_SPACE) <= set(TUNED_GAINS)
PRUNER_STARTUP_TRIALS = 5      # trials that always run all their seeds, the pruner's first medians
SAMPLER_SEED = 0


def optuna_module():
    """Optuna, or the one-line error that says which extra installs it."""
    from hil.extras import require

    optuna = require("optuna", "tune", "hil tune")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


@dataclass
class TrialOutcome:
    number: int
    params: dict[str, float]
    state: str                       # "complete", "pruned", "failed"
    lap_time_s: float | None         # mean over the seeds run
    seeds_run: int
    why: str = ""                    # the failed spec, for a failed trial
    records: list[dict] = field(default_factory=list)


@dataclass
class OffsetResult:
    offset_mm: float
    baseline: TrialOutcome | None    # the scenario's own settings
    best: TrialOutcome | None        # the best complete trial (None: no settings passed every seed)
    counts: dict[str, int]           # trials per state, this study in total

    @property
    def improved(self) -> bool:
        if self.best is None or self.best.lap_time_s is None:
            return False
        base = self.baseline
        return base is None or base.state != "complete" or base.lap_time_s is None or \
            self.best.lap_time_s < base.lap_time_s


def with_settings(loaded: LoadedScenario, params: dict[str, float]) -> LoadedScenario:
    fw = loaded.scenario.firmware.model_copy(update=params)
    return replace(loaded, scenario=loaded.scenario.model_copy(update={"firmware": fw}))


def baseline_params(loaded: LoadedScenario, offset_mm: float) -> dict[str, float]:
    """The scenario's own settings at this offset (its gains table applied), clipped into the search space."""
    fw = loaded.scenario.firmware.at_offset(offset_mm)
    out = {}
    for name, (lo, hi, _) in SEARCH_SPACE.items():
        out[name] = min(max(float(getattr(fw, name)), lo), hi)
    return out


def _lap_time(record: dict) -> float:
    lap = record["metrics"].get("lap_time_s")
    return float(lap) if lap is not None else math.inf


def _failure(record: dict) -> str:
    failed = [f"{s['name']}.{s['measurement']}" for s in record["specs"] if not s["passed"]]
    return f"seed {record['seed']}: {', '.join(failed) or 'not completed'}"


def tune_offset(loaded: LoadedScenario, offset_mm: float, seeds: list[int], trials: int, storage,
                workers: int | None = None, scheduler: str | None = None, batch: int | None = None,
                on_trial: Callable[[TrialOutcome], None] | None = None) -> OffsetResult:
    """Run the study of one offset up to ``trials`` trials in all; its baseline and best trial."""
    optuna = optuna_module()
    from optuna.distributions import FloatDistribution
    from optuna.trial import TrialState

    on_trial = on_trial or (lambda outcome: None)
    distributions = {name: FloatDistribution(lo, hi, log=log) for name, (lo, hi, log) in SEARCH_SPACE.items()}
    study = optuna.create_study(
        study_name=f"{loaded.scenario.name}@{offset_mm:g}mm", storage=storage, load_if_exists=True,
        direction="minimize", sampler=optuna.samplers.TPESampler(seed=SAMPLER_SEED),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=PRUNER_STARTUP_TRIALS, n_warmup_steps=0))
    for stale in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):  # an interrupted session's
        study.tell(stale.number, state=TrialState.FAIL)
    if not study.trials:
        study.enqueue_trial(baseline_params(loaded, offset_mm), user_attrs={"baseline": True})
    batch = batch or workers or os.cpu_count() or 1
    outcomes: dict[int, TrialOutcome] = {}
    while len(study.trials) < trials:
        asked = [study.ask(distributions) for _ in range(min(batch, trials - len(study.trials)))]
        live = {t.number: t for t in asked}
        for t in asked:
            outcomes[t.number] = TrialOutcome(t.number, dict(t.params), "complete", None, 0)
        try:
            for step, seed in enumerate(seeds):
                numbers = list(live)
                jobs = [Job(RunPlan(with_settings(loaded, live[n].params), offset_mm, seed), rerun=False)
                        for n in numbers]
                for number, record in zip(numbers, run_jobs(jobs, workers, scheduler)):
                    trial, outcome = live[number], outcomes[number]
                    outcome.records.append(record)
                    outcome.seeds_run = step + 1
                    if not record["passed"]:
                        outcome.state, outcome.why = "failed", _failure(record)
                        study.tell(trial, state=TrialState.FAIL)
                        del live[number]
                        continue
                    laps = [_lap_time(r) for r in outcome.records]
                    outcome.lap_time_s = sum(laps) / len(laps)
                    trial.report(outcome.lap_time_s, step)
                    if trial.should_prune():
                        outcome.state = "pruned"
                        study.tell(trial, state=TrialState.PRUNED)
                        del live[number]
                if not live:
                    break
        except (KeyboardInterrupt, SweepInterrupted):
            for trial in live.values():
                study.tell(trial, state=TrialState.FAIL)
            raise
        for number, trial in live.items():
            study.tell(trial, outcomes[number].lap_time_s)
        for t in asked:
            on_trial(outcomes[t.number])
    return _result(study, offset_mm, outcomes)


def _result(study, offset_mm: float, outcomes: dict[int, TrialOutcome]) -> OffsetResult:
    from optuna.trial import TrialState

    names = {TrialState.COMPLETE: "complete", TrialState.PRUNED: "pruned", TrialState.FAIL: "failed"}
    counts = {name: 0 for name in names.values()}
    baseline = best = None
    for t in study.get_trials(deepcopy=False):
        if t.state not in names:
            continue
        counts[names[t.state]] += 1
        outcome = outcomes.get(t.number) or TrialOutcome(t.number, dict(t.params), names[t.state],
                                                          t.value if t.state == TrialState.COMPLETE else None, 0)
        if t.user_attrs.get("baseline"):
            baseline = outcome
        if t.state == TrialState.COMPLETE and (best is None or t.value < best.lap_time_s):
            best = outcome
    return OffsetResult(offset_mm, baseline, best, counts)


def gains_text(source: Path, out: Path, name: str, results: list[OffsetResult], seeds: list[int]) -> str:
    """The gains table as a scenario file that extends the tuned one (``firmware.gains_by_offset``)."""
    extends = os.path.relpath(source.resolve(), out.resolve().parent)
    lines = [f"# Written by hil tune from {source.name}: seeds {seeds[0]}–{seeds[-1]}, every spec passing on each.",
             "# Run it as the scenario itself (it extends it), or copy gains_by_offset into the scenario."]
    for r in results:
        before = f"{r.baseline.lap_time_s:.3f} s" if r.baseline and r.baseline.state == "complete" else \
            f"failed ({r.baseline.why})" if r.baseline else "not run"
        after = f"{r.best.lap_time_s:.3f} s (trial {r.best.number})" if r.best else "no settings passed"
        lines.append(f"# l = {r.offset_mm:g} mm: lap {after}, the scenario's settings {before}; "
                     f"{sum(r.counts.values())} trials: {r.counts['complete']} complete, "
                     f"{r.counts['pruned']} pruned, {r.counts['failed']} failed")
    lines += ["schema_version: 1", f"name: {name}", f"extends: {extends}", "firmware:", "  gains_by_offset:"]
    entries = [r for r in results if r.best is not None]
    for r in entries:
        params = r.best.params if r.best is not None else {}
        values = ", ".join(f"{k}: {params[k]:.4g}" for k in SEARCH_SPACE)
        lines.append(f"    - {{offset_mm: {r.offset_mm:g}, {values}}}")
    if not entries:
        lines[-1] = "  gains_by_offset: []"
    return "\n".join(lines) + "\n"
