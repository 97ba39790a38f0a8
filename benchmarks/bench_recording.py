"""Time ``write_recording`` for a run of about 25 000 steps; print ms and MB.

    python benchmarks/bench_recording.py [SCENARIO]

With a scenario file it records a real run (``hil.runner.execute``, first offset
and seed); without one it uses the synthetic outcome of ``tests/test_recording.py``
(calibration + 15 000-step mapping lap + 9 800-step fast lap).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from hil.recording import write_recording  # noqa: E402

REPEATS = 5


def real_outcome(scenario: str):
    """A real run of ``scenario`` (first offset and seed), its evaluation and verdicts."""
    from hil.evaluation import evaluate
    from hil.runner import execute, expand_runs
    from hil.scenario_loader import load_scenario
    from hil.specs import judge

    outcome = execute(expand_runs(load_scenario(Path(scenario)))[0])
    return outcome, evaluate(outcome), judge(outcome)[0]


def synthetic():
    """The synthetic ~25 000-step outcome of the recording tests (its wall time is not a real run's)."""
    from test_recording import VERDICTS, synthetic_outcome

    outcome, evaluation = synthetic_outcome(15_000, 9_800)
    return outcome, evaluation, VERDICTS


def main() -> None:
    real = len(sys.argv) > 1
    outcome, evaluation, verdicts = real_outcome(sys.argv[1]) if real else synthetic()
    steps = len(outcome.trace)
    with tempfile.TemporaryDirectory() as tmp:
        times = []
        for i in range(REPEATS):
            t0 = time.perf_counter()
            path = write_recording(outcome, evaluation, verdicts, Path(tmp) / f"run{i}.rrd")
            times.append(time.perf_counter() - t0)
        size_mb = path.stat().st_size / 1e6
    best, median = min(times), sorted(times)[len(times) // 2]
    print(f"write_recording: {steps} steps, best {1e3 * best:.1f} ms, median {1e3 * median:.1f} ms "
          f"({1e6 * median / steps:.2f} µs/step), {size_mb:.2f} MB")
    if real:
        overhead = 100 * median / outcome.wall_time_s
        print(f"run wall time {outcome.wall_time_s:.2f} s → recording overhead {overhead:.0f} %")


if __name__ == "__main__":
    main()
