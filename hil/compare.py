"""Compare two sets of runs (baseline, candidate) over seeds: quantities and pass rates.

Runs are grouped by scenario name and offset; the seeds of a group are samples of a
noisy closed loop (``hil.stats``). With at least ``MIN_SAMPLES`` seeds per side a
quantity regresses only when it is significantly worse (p < alpha) *and* its mean
difference exceeds the tolerance of ``hil/tolerances.yaml`` (a minimum effect size); a
spec's pass rate regresses when it drops significantly or from 100 % by several seeds.
With fewer seeds a group is compared seed by seed under the tolerance rules, as a band
per run. The firmware may differ (that is the point). Method and formats:
``docs/regression.md``.
"""

from __future__ import annotations

import fnmatch
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from hil import stats
from hil.errors import HilError
from hil.stats import Difference, Interval

DEFAULT_TOLERANCES = Path(__file__).with_name("tolerances.yaml")
WORSE = ("higher", "lower", "either", "ignore")
RunKey = tuple[str, float, int]  # scenario, offset_mm, seed
GroupKey = tuple[str, float]     # scenario, offset_mm: the seeds of a group are samples
ALPHA = 0.01
NEW_FAILURES = 5   # a spec that passed on every baseline seed and fails on this many candidate seeds regressed
COMPLETED = "run.completed"      # the pseudo-verdict "every lap of the run reached its end"
UNCOMPARED = f"not compared (fewer than {stats.MIN_SAMPLES} seeds on a side and no seed in common)"


def key_text(key: RunKey) -> str:
    return f"{key[0]} l={key[1]:g} mm seed={key[2]}"


def group_text(key: GroupKey) -> str:
    return f"{key[0]} l={key[1]:g} mm"


def keys_text(keys: list, most: int = 8) -> str:
    """Runs (or groups) named one by one up to ``most``, then counted."""
    shown = ", ".join(key_text(k) if len(k) == 3 else group_text(k) for k in keys[:most])
    return shown + (f" and {len(keys) - most} more" if len(keys) > most else "")


def seeds_text(seeds, most: int = 12) -> str:
    """``1–10`` for a run of consecutive seeds, else a list (counted past ``most``)."""
    seeds = sorted(seeds)
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}–{seeds[-1]}"
    shown = ", ".join(map(str, seeds[:most]))
    return shown + (f" and {len(seeds) - most} more" if len(seeds) > most else "")


# --------------------------------------------------------------------------- tolerance rules
@dataclass(frozen=True)
class Rule:
    """A quantity regresses when it moves the ``worse`` way by more than ``max(abs, rel·|baseline|)``."""

    worse: str = "either"
    abs: float = 0.0
    rel: float = 0.0

    def allowed(self, base: float) -> float:
        return max(self.abs, self.rel * abs(base))

    def worsening(self, delta: float) -> float:
        """How much worse a change of ``delta`` is (negative: better; ``either``: any change is worse)."""
        return {"higher": delta, "lower": -delta, "either": abs(delta), "ignore": 0.0}[self.worse]

    def regressed(self, base: float | None, cand: float | None) -> bool:
        """The per-seed rule: worse by more than the band around the baseline value."""
        if self.worse == "ignore" or base is None:
            return False
        if cand is None:
            return True  # the candidate lost the value (e.g. no map)
        return self.worsening(cand - base) > self.allowed(base) * (1 + 1e-12)

    def mark(self, diff: Difference, base_mean: float, alpha: float) -> str:
        """``REGRESSED`` / ``improved`` when the change is significant (p < alpha) and its mean exceeds
        the tolerance at the baseline mean (the minimum effect size); else ``~``."""
        if self.worse == "ignore" or not diff.p < alpha:
            return "~"
        worse, allowed = self.worsening(diff.mean), self.allowed(base_mean) * (1 + 1e-12)
        if worse > allowed:
            return "REGRESSED"
        return "improved" if -worse > allowed else "~"


@dataclass(frozen=True)
class Tolerances:
    default: Rule
    rules: dict[str, Rule]  # exact keys and shell patterns, in file order

    def rule(self, quantity: str) -> Rule:
        if quantity in self.rules:
            return self.rules[quantity]
        return next((r for pat, r in self.rules.items() if fnmatch.fnmatchcase(quantity, pat)), self.default)


def _rule(value, where: str) -> Rule:
    if not isinstance(value, dict):
        raise HilError(f"{where}: expected a mapping like {{worse: higher, abs: 0.5, rel: 0.1}}")
    unknown = set(value) - {"worse", "abs", "rel"}
    if unknown:
        raise HilError(f"{where}.{sorted(unknown)[0]}: unknown key (known: worse, abs, rel)")
    worse = value.get("worse", "either")
    if worse not in WORSE:
        raise HilError(f"{where}.worse: '{worse}' is not one of {', '.join(WORSE)}")
    limits = {}
    for name in ("abs", "rel"):
        number = value.get(name, 0.0)
        if isinstance(number, bool) or not isinstance(number, (int, float)) or number < 0:
            raise HilError(f"{where}.{name}: '{number}' is not a number ≥ 0")
        limits[name] = float(number)
    return Rule(worse, **limits)


def load_tolerances(path: Path | None = None) -> Tolerances:
    """The rules of a tolerance file (default: the shipped one); a bad file is a one-line ``HilError``."""
    path = Path(path) if path is not None else DEFAULT_TOLERANCES
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise HilError(f"{path}: no such tolerance file") from None
    except OSError as err:
        raise HilError(f"{path}: cannot read: {err.strerror or err}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f":{mark.line + 1}" if mark else ""
        raise HilError(f"{path}{line}: not YAML: {getattr(err, 'problem', None) or err}") from None
    if not isinstance(doc, dict):
        raise HilError(f"{path}: expected a mapping with 'default' and 'metrics'")
    unknown = set(doc) - {"default", "metrics"}
    if unknown:
        raise HilError(f"{path}: {sorted(unknown)[0]}: unknown key (known: default, metrics)")
    metrics = doc.get("metrics") or {}
    if not isinstance(metrics, dict):
        raise HilError(f"{path}: metrics: expected a mapping of metric name → rule")
    default = _rule(doc.get("default", {}), f"{path}: default")
    return Tolerances(default, {str(k): _rule(v, f"{path}: metrics.{k}") for k, v in metrics.items()})


# --------------------------------------------------------------------------- per-seed rules (few seeds)
@dataclass(frozen=True)
class Delta:
    key: RunKey
    quantity: str
    base: float | None
    cand: float | None
    allowed: float | None  # None: not judged
    regressed: bool

    @property
    def delta(self) -> float | None:
        return None if self.base is None or self.cand is None else self.cand - self.base

    @property
    def changed(self) -> bool:
        """Moved by more than rounding (1e-9 relative): what the tables list as a change."""
        if self.base is None or self.cand is None:
            return self.base != self.cand
        return abs(self.cand - self.base) > stats.ROUNDING * max(abs(self.base), abs(self.cand))

    def describe(self) -> str:
        return (f"{key_text(self.key)} {self.quantity}: {fmt(self.base)} → {fmt(self.cand)} "
                f"(Δ {fmt(self.delta)}, allowed {fmt(self.allowed)})")


@dataclass(frozen=True)
class VerdictChange:
    key: RunKey
    spec: str                # SPEC.MEASUREMENT
    base_passed: bool | None  # None: the baseline had no such verdict, or it did not apply (n/a)
    cand_passed: bool | None
    cand_value: float | None
    limit: float | None
    unit: str

    @property
    def regressed(self) -> bool:
        """Passed in the baseline, fails in the candidate; an absent or n/a verdict is not compared."""
        return self.base_passed is True and self.cand_passed is False

    def describe(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return (f"{key_text(self.key)} {self.spec}: {verdict_text(self.base_passed)} → "
                f"{verdict_text(self.cand_passed)} ({fmt(self.cand_value)}{unit}, limit ≤ {fmt(self.limit)}{unit})")


# --------------------------------------------------------------------------- over seeds
@dataclass(frozen=True)
class QuantityChange:
    """One quantity of a group over its seeds: both means with intervals, the difference, the mark."""

    group: GroupKey
    quantity: str
    base: Interval | None
    cand: Interval | None
    diff: Difference | None
    allowed: float | None       # the minimum effect size: the tolerance at the baseline mean
    mark: str                   # REGRESSED | improved | ~
    lost: tuple[int, ...] = ()  # seeds where the baseline had a value and the candidate none
    note: str = ""

    @property
    def regressed(self) -> bool:
        return self.mark == "REGRESSED"

    @property
    def identical(self) -> bool:
        """Equal (to rounding) on every seed of both sides: nothing to show."""
        return (self.diff is not None and self.diff.paired and self.diff.mean == 0.0 and self.diff.low == 0.0
                and self.diff.high == 0.0 and not self.lost)

    def describe(self) -> str:
        d = self.diff
        text = f"{group_text(self.group)} {self.quantity}: {interval_text(self.base)} → {interval_text(self.cand)}"
        if d is not None:
            text += (f", Δ {signed(d.mean)} [{signed(d.low)}, {signed(d.high)}] (95 % CI), p = {p_text(d.p)} "
                     f"({d.test}, {seeds_count(d)}), allowed {fmt(self.allowed)}")
        return text + (f"; {self.note}" if self.note else "")


@dataclass(frozen=True)
class PassRateChange:
    """A spec's pass rate over the seeds of a group (n/a and absent verdicts left out)."""

    group: GroupKey
    spec: str
    base_passed: int
    base_total: int
    cand_passed: int
    cand_total: int
    p: float
    regressed: bool
    flipped: tuple[int, ...] = ()   # seeds run by both: passed in the baseline, fail in the candidate
    fixed: tuple[int, ...] = ()     # failed in the baseline, pass in the candidate

    @property
    def changed(self) -> bool:
        moved = self.base_passed * self.cand_total != self.cand_passed * self.base_total
        return bool(self.flipped or self.fixed or moved)

    def describe(self) -> str:
        flips = f", flipped on seed(s) {seeds_text(self.flipped)}" if self.flipped else ""
        return (f"{group_text(self.group)} {self.spec}: passed {self.base_passed}/{self.base_total} → "
                f"{self.cand_passed}/{self.cand_total} seeds (Fisher p = {p_text(self.p)}){flips}")


def rate_regressed(base_passed: int, base_total: int, cand_passed: int, cand_total: int,
                   alpha: float) -> tuple[float, bool]:
    """Fisher's p and whether the pass rate regressed: it dropped significantly, or the baseline passed
    on every seed and the candidate fails on at least ``NEW_FAILURES`` seeds."""
    p = stats.pass_rate_p(base_passed, base_total, cand_passed, cand_total)
    dropped = cand_passed * base_total < base_passed * cand_total
    always = base_total > 0 and base_passed == base_total
    return p, dropped and (p < alpha or (always and cand_total - cand_passed >= NEW_FAILURES))


@dataclass
class GroupComparison:
    """The runs of one (scenario, offset) on both sides, compared over seeds or seed by seed."""

    key: GroupKey
    base_seeds: list[int]
    cand_seeds: list[int]
    statistical: bool          # False: too few seeds, compared per seed under the tolerance bands
    paired: bool               # the samples are the seeds both sides ran
    test: str = "t"
    quantities: list[QuantityChange] = field(default_factory=list)
    pass_rates: list[PassRateChange] = field(default_factory=list)
    deltas: list[Delta] = field(default_factory=list)              # per seed
    verdicts: list[VerdictChange] = field(default_factory=list)    # per seed
    scenario_changed: bool = False
    warnings: list[str] = field(default_factory=list)

    @property
    def common_seeds(self) -> list[int]:
        return sorted(set(self.base_seeds) & set(self.cand_seeds))

    @property
    def regressions(self) -> list:
        return ([r for r in self.pass_rates if r.regressed] + [q for q in self.quantities if q.regressed]
                + [v for v in self.verdicts if v.regressed] + [d for d in self.deltas if d.regressed])

    def samples_text(self) -> str:
        """How the group was compared, e.g. ``10 paired seeds (1–10), paired t``."""
        if not self.statistical:
            return f"{len(self.common_seeds)} seed(s) in common ({seeds_text(self.common_seeds)}), compared per seed"
        if self.paired:
            text = f"{len(self.common_seeds)} paired seeds ({seeds_text(self.common_seeds)}), {_test_name(self)}"
            for side, seeds in (("baseline", self.base_seeds), ("candidate", self.cand_seeds)):
                alone = sorted(set(seeds) - set(self.common_seeds))
                if alone:
                    text += f"; seed(s) {seeds_text(alone)} only in the {side}, left out"
            return text
        return (f"unpaired: baseline seeds {seeds_text(self.base_seeds)}, candidate seeds "
                f"{seeds_text(self.cand_seeds)}, {_test_name(self)}")


def _test_name(group: GroupComparison) -> str:
    return {("t", True): "paired t-test", ("t", False): "Welch t-test", ("rank", True): "Wilcoxon signed-rank",
            ("rank", False): "Mann-Whitney U"}[group.test, group.paired]


@dataclass
class Comparison:
    groups: list[GroupComparison] = field(default_factory=list)
    missing: list[GroupKey] = field(default_factory=list)   # only in the baseline
    new: list[GroupKey] = field(default_factory=list)       # only in the candidate
    uncompared: list[GroupKey] = field(default_factory=list)  # in both, too few seeds and none in common
    baseline_firmware: list[str] = field(default_factory=list)
    candidate_firmware: list[str] = field(default_factory=list)
    alpha: float = ALPHA

    @property
    def regressions(self) -> list:
        return [r for g in self.groups for r in g.regressions]

    @property
    def regressed(self) -> bool:
        return bool(self.regressions)

    @property
    def warnings(self) -> list[str]:
        return [w for g in self.groups for w in g.warnings]


def run_key(run: dict) -> RunKey:
    return run["scenario"], float(run["offset_mm"]), int(run["seed"])


def firmware_text(run: dict) -> str:
    fw = run["firmware"]
    return f"{fw['name']} {fw['version']} ({fw['build_id']}, target {run.get('target', '?')})"


def index_runs(runs: list[dict], source: str) -> dict[RunKey, dict]:
    """Runs by (scenario, offset, seed); two runs of one key (two firmwares in one folder) are an error."""
    index: dict[RunKey, dict] = {}
    for run in runs:
        key = run_key(run)
        if key in index:
            raise HilError(f"{source}: two runs of {key_text(key)} ({firmware_text(index[key])} and "
                           f"{firmware_text(run)}); give a folder or file of one firmware")
        index[key] = run
    return index


def group_runs(runs: list[dict], source: str) -> dict[GroupKey, dict[int, dict]]:
    """Runs by (scenario, offset), then by seed; two runs of one seed are an error (``index_runs``)."""
    groups: dict[GroupKey, dict[int, dict]] = defaultdict(dict)
    for key, run in index_runs(runs, source).items():
        groups[key[:2]][key[2]] = run
    return dict(groups)


def quantities(run: dict) -> dict[str, float | None]:
    """The metrics of a run and its spec measurements (SPEC.MEASUREMENT) that are not metrics too;
    a verdict that did not apply (``passed`` null) has no measurement."""
    values = dict(run["metrics"])
    for spec in run["specs"]:
        if spec.get("passed") is not None and f"{spec['name']}_{spec['measurement']}" not in values:
            values[f"{spec['name']}.{spec['measurement']}"] = spec["value"]
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in values.items()}


def verdicts(run: dict) -> dict[str, dict]:
    """The verdicts of a run by SPEC.MEASUREMENT, and ``run.completed``."""
    out = {f"{s['name']}.{s['measurement']}": s for s in run["specs"]}
    out[COMPLETED] = {"passed": bool(run.get("completed", True)), "value": None, "limit": None, "unit": ""}
    return out


def compare_run(base: dict, cand: dict, tolerances: Tolerances) -> tuple[list[Delta], list[VerdictChange]]:
    """Per-seed rules: deltas of every quantity either run has, and the verdicts whose pass/fail changed."""
    key = run_key(cand)
    qb, qc = quantities(base), quantities(cand)
    deltas = []
    for name in sorted(qb.keys() | qc.keys()):
        rule = tolerances.rule(name)
        b, c = qb.get(name), qc.get(name)
        if rule.worse == "ignore" or (b is None and c is None):
            continue
        deltas.append(Delta(key, name, b, c, rule.allowed(b) if b is not None else None, rule.regressed(b, c)))
    vb, vc = verdicts(base), verdicts(cand)
    changes = []
    for name in sorted(vb.keys() | vc.keys()):
        vb_, vc_ = vb.get(name), vc.get(name)
        passed_b, passed_c = (vb_["passed"] if vb_ else None), (vc_["passed"] if vc_ else None)
        if passed_b != passed_c:
            changes.append(VerdictChange(key, name, passed_b, passed_c, vc_["value"] if vc_ else None,
                                         vc_["limit"] if vc_ else None, (vc_ or vb_ or {})["unit"]))
    return deltas, changes


def _quantity(key: GroupKey, name: str, rule: Rule, base: list, cand: list, paired: bool, seeds: list[int],
              alpha: float, test: str) -> QuantityChange | None:
    """One quantity over seeds (``base``/``cand`` values in seed order; paired: the same ``seeds``)."""
    b_int, c_int = stats.mean_interval(base), stats.mean_interval(cand)
    if b_int is None and c_int is None:
        return None
    diff = (stats.paired_difference if paired else stats.unpaired_difference)(base, cand, test)
    allowed = rule.allowed(b_int.mean) if b_int is not None else None
    mark = rule.mark(diff, b_int.mean, alpha) if diff is not None and b_int is not None else "~"
    lost = tuple(s for s, b, c in zip(seeds, base, cand) if b is not None and c is None) if paired else ()
    notes = [f"no value on seed(s) {seeds_text(lost)}"] if lost else []
    have_b, have_c = sum(v is not None for v in base), sum(v is not None for v in cand)
    if have_c * len(base) < have_b * len(cand):   # values lost: judged like a pass rate
        p_lost, lost_regressed = rate_regressed(have_b, len(base), have_c, len(cand), alpha)
        notes.append(f"a value on {have_c}/{len(cand)} seeds, was {have_b}/{len(base)}, Fisher p = {p_text(p_lost)}")
        mark = "REGRESSED" if lost_regressed else mark
    note = "; ".join(notes)
    return QuantityChange(key, name, b_int, c_int, diff, allowed, mark, lost, note)


def _pass_rate(key: GroupKey, name: str, base: list, cand: list, seeds: list[int] | None,
               alpha: float) -> PassRateChange | None:
    """A verdict's pass rate (``True``/``False``; ``None`` = absent or n/a, left out) over seeds."""
    b = [v for v in base if v is not None]
    c = [v for v in cand if v is not None]
    if not b or not c:
        return None
    p, regressed = rate_regressed(sum(b), len(b), sum(c), len(c), alpha)
    flipped: tuple[int, ...] = ()
    fixed: tuple[int, ...] = ()
    if seeds is not None:
        flipped = tuple(s for s, x, y in zip(seeds, base, cand) if x is True and y is False)
        fixed = tuple(s for s, x, y in zip(seeds, base, cand) if x is False and y is True)
    return PassRateChange(key, name, sum(b), len(b), sum(c), len(c), p, regressed, flipped, fixed)


def compare_group(key: GroupKey, base: dict[int, dict], cand: dict[int, dict], tolerances: Tolerances,
                  alpha: float = ALPHA, test: str = "t", min_samples: int = stats.MIN_SAMPLES) -> GroupComparison:
    """Compare the runs of one (scenario, offset): over seeds when both sides have ``min_samples``
    (paired on the seeds both ran when there are that many), else per seed on the common seeds."""
    common = sorted(base.keys() & cand.keys())
    paired = len(common) >= min_samples
    statistical = paired or (len(base) >= min_samples and len(cand) >= min_samples)
    group = GroupComparison(key, sorted(base), sorted(cand), statistical, paired, test)
    group.scenario_changed = ({r.get("scenario_hash") for r in base.values()}
                              != {r.get("scenario_hash") for r in cand.values()})
    if not statistical:
        few = min(len(base), len(cand))
        group.warnings.append(f"{group_text(key)}: {few} seed(s): no noise estimate, compared per seed with "
                              f"today's tolerance bands; run ≥ {min_samples} seeds per side (e.g. hil sweep "
                              f"--seeds 10) for a statistical comparison")
        for seed in common:
            deltas, changes = compare_run(base[seed], cand[seed], tolerances)
            group.deltas += deltas
            group.verdicts += changes
        return group
    b_runs = [base[s] for s in common] if paired else [base[s] for s in sorted(base)]
    c_runs = [cand[s] for s in common] if paired else [cand[s] for s in sorted(cand)]
    seeds = common if paired else None
    if test == "rank":
        floor = stats.min_p(len(b_runs), len(c_runs), paired, test)
        if floor >= alpha:
            group.warnings.append(f"{group_text(key)}: the {_test_name(group)} test cannot reach p < {alpha:g} "
                                  f"with {len(b_runs)} vs {len(c_runs)} seeds (smallest p {floor:.2g}): "
                                  "nothing can be marked; run more seeds or use --test t")
    qb, qc = [quantities(r) for r in b_runs], [quantities(r) for r in c_runs]
    for name in sorted({n for q in qb + qc for n in q}):
        rule = tolerances.rule(name)
        if rule.worse != "ignore":
            quantity = _quantity(key, name, rule, [q.get(name) for q in qb], [q.get(name) for q in qc], paired,
                                 seeds or [], alpha, test)
            if quantity is not None:
                group.quantities.append(quantity)
    vb, vc = [verdicts(r) for r in b_runs], [verdicts(r) for r in c_runs]
    for name in sorted({n for v in vb + vc for n in v}):
        row = _pass_rate(key, name, [v.get(name, {}).get("passed") for v in vb],
                         [v.get(name, {}).get("passed") for v in vc], seeds, alpha)
        if row is not None:
            group.pass_rates.append(row)
    return group


def compare_runs(baseline: list[dict], candidate: list[dict], tolerances: Tolerances,
                 sources: tuple[str, str] = ("BASELINE", "CANDIDATE"), alpha: float = ALPHA, test: str = "t",
                 min_samples: int = stats.MIN_SAMPLES) -> Comparison:
    """Compare every (scenario, offset) present in both sets; nothing comparable is a ``HilError``."""
    if not 0.0 < alpha < 1.0:
        raise HilError(f"--alpha: {alpha:g} is not a significance level between 0 and 1")
    if test not in stats.TESTS:
        raise HilError(f"--test: '{test}' is not one of {', '.join(stats.TESTS)}")
    base_g, cand_g = group_runs(baseline, sources[0]), group_runs(candidate, sources[1])
    comp = Comparison(missing=sorted(base_g.keys() - cand_g.keys()), new=sorted(cand_g.keys() - base_g.keys()),
                      baseline_firmware=sorted({firmware_text(r) for r in baseline}),
                      candidate_firmware=sorted({firmware_text(r) for r in candidate}), alpha=alpha)
    for key in sorted(base_g.keys() & cand_g.keys()):
        group = compare_group(key, base_g[key], cand_g[key], tolerances, alpha, test, min_samples)
        if group.statistical or group.common_seeds:
            comp.groups.append(group)
        else:
            comp.uncompared.append(key)
    if not comp.groups:
        raise HilError(f"{sources[0]} and {sources[1]} have nothing to compare: no scenario and offset with a seed "
                       f"in common or ≥ {min_samples} seeds on each side")
    return comp


# --------------------------------------------------------------------------- text
def fmt(value: float | None) -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.4g}"


def signed(value: float | None) -> str:
    return "—" if value is None or math.isnan(value) else f"{value:+.3g}"


def p_text(p: float) -> str:
    return "—" if math.isnan(p) else f"{p:.2g}"


def interval_text(iv: Interval | None) -> str:
    """``17.9 ± 4.6`` (mean ± half the 95 % interval), ``17.9`` alone for one seed."""
    if iv is None:
        return "—"
    return f"{iv.mean:.4g}" if math.isnan(iv.low) else f"{iv.mean:.4g} ± {iv.half_width:.2g}"


def diff_text(d: Difference | None) -> str:
    if d is None:
        return "—"
    return signed(d.mean) if math.isnan(d.low) else f"{signed(d.mean)} [{signed(d.low)}, {signed(d.high)}]"


def seeds_count(d: Difference) -> str:
    return f"{d.n_base} seeds" if d.paired else f"{d.n_base} vs {d.n_cand} seeds"


def verdict_text(passed: bool | None) -> str:
    return {True: "pass", False: "FAIL", None: "—"}[passed]


def rate_text(passed: int, total: int) -> str:
    return f"{passed}/{total}"


def to_markdown(comp: Comparison, baseline: str, candidate: str) -> str:
    """A CI comment: the outcome, the regressions, then per (scenario, offset) every compared quantity."""
    regs = comp.regressions
    status = (f"❌ **{len(regs)} regression(s)** in {len({r_group(r) for r in regs})} of {len(comp.groups)} "
              "scenario/offset groups" if regs else f"✅ no regression in {len(comp.groups)} scenario/offset groups")
    lines = ["## HIL regression check", "", status, "",
             f"- baseline `{baseline}`: " + "; ".join(comp.baseline_firmware),
             f"- candidate `{candidate}`: " + "; ".join(comp.candidate_firmware),
             f"- a quantity regresses when p < {comp.alpha:g} and its mean difference exceeds the tolerance; "
             "intervals are 95 % t intervals (docs/regression.md)"]
    for label, keys in (("only in the baseline (not run by the candidate)", comp.missing),
                        ("only in the candidate", comp.new), (UNCOMPARED, comp.uncompared)):
        if keys:
            lines.append(f"- {label} ({len(keys)}): " + keys_text(keys))
    lines += [f"- ⚠️ {w}" for w in comp.warnings]
    if regs:
        lines += ["", "### Regressions", "", *(f"- {r.describe()}" for r in regs)]
    for g in comp.groups:
        lines += ["", f"### {group_text(g.key)}: {g.samples_text()}", ""]
        if g.scenario_changed:
            lines += ["scenario content differs between the sides", ""]
        if g.statistical:
            lines += _markdown_quantities(g) + _markdown_pass_rates(g)
        else:
            lines += _markdown_per_seed(g)
    return "\n".join(lines) + "\n"


def r_group(regression) -> GroupKey:
    """The (scenario, offset) of any kind of regression row."""
    return regression.group if hasattr(regression, "group") else regression.key[:2]


def _markdown_quantities(g: GroupComparison) -> list[str]:
    shown = [q for q in g.quantities if not q.identical]
    lines = ["| quantity | baseline | candidate | Δ [95 % CI] | p | allowed | |", "|---|---:|---:|---:|---:|---:|---|"]
    for q in shown:
        mark = {"REGRESSED": "❌ REGRESSED", "improved": "improved"}.get(q.mark, "~")
        note = f" ({q.note})" if q.note else ""
        lines.append(f"| `{q.quantity}` | {interval_text(q.base)} | {interval_text(q.cand)} | {diff_text(q.diff)} | "
                     f"{p_text(q.diff.p) if q.diff else '—'} | {fmt(q.allowed)} | {mark}{note} |")
    same = len(g.quantities) - len(shown)
    return lines + (["", f"{same} more quantities identical on every seed."] if same else [])


def _markdown_pass_rates(g: GroupComparison) -> list[str]:
    rows = [r for r in g.pass_rates if r.changed]
    if not rows:
        return []
    lines = ["", "| spec | baseline passed | candidate passed | Fisher p | flipped to FAIL on seeds | |",
             "|---|---:|---:|---:|---|---|"]
    for r in rows:
        lines.append(f"| `{r.spec}` | {rate_text(r.base_passed, r.base_total)} | "
                     f"{rate_text(r.cand_passed, r.cand_total)} | {p_text(r.p)} | {seeds_text(r.flipped)} | "
                     f"{'❌ REGRESSED' if r.regressed else ''} |")
    return lines


def _markdown_per_seed(g: GroupComparison) -> list[str]:
    lines = []
    if g.verdicts:
        lines += ["#### Verdict changes", "", "| seed | spec | baseline | candidate | value | limit |",
                  "|---:|---|---|---|---:|---:|"]
        for v in g.verdicts:
            unit = f" {v.unit}" if v.unit else ""
            lines.append(f"| {v.key[2]} | `{v.spec}` | {verdict_text(v.base_passed)} | {verdict_text(v.cand_passed)}"
                         f" | {fmt(v.cand_value)}{unit} | {fmt(v.limit)}{unit} |")
        lines.append("")
    header = ["| seed | metric | baseline | candidate | Δ | allowed | |", "|---:|---|---:|---:|---:|---:|---|"]
    regressed = [d for d in g.deltas if d.regressed]
    if regressed:
        lines += ["#### Metric regressions", "", *header, *(_delta_row(d) for d in regressed), ""]
    changed = [d for d in g.deltas if d.changed]
    return lines + [f"<details><summary>all changed metrics ({len(changed)} of {len(g.deltas)})</summary>", "",
                    *header, *(_delta_row(d) for d in changed), "", "</details>"]


def _delta_row(d: Delta) -> str:
    return (f"| {d.key[2]} | `{d.quantity}` | {fmt(d.base)} | {fmt(d.cand)} | {fmt(d.delta)} | {fmt(d.allowed)} | "
            f"{'❌ regressed' if d.regressed else ''} |")
