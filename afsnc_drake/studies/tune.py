"""Equal-budget tuning of every controller's gains: ``afsnc-drake tune TUNE.yaml --out DIR``
(THEORY.md section 13).

Every controller gets the same number of trials (``budget``), the same search-space rule,
the same training scenarios and seeds and the same objective. A trial is a set of gain
*multipliers*: each tuned gain of the controller is its value in each training scenario
times a multiplier drawn log-uniformly from ``[1 / relative_range, relative_range]``, so
one trial fits every arm (gains that differ per joint keep their ratios). The multipliers
are chosen by Optuna's TPE sampler (or uniformly at random, ``sampler: random``); the
first trial of every controller is its scenario gains (all multipliers 1), so a tuned
controller is never worse than its given gains on the training objective.

Each trial is a short closed-loop run on every training scenario and seed, through the
sweep machinery (:func:`afsnc_drake.studies.sweep.run_sweep`: a process pool or Dask, every finished
run on disk at once). Trials are asked in rounds of ``batch`` per controller (Optuna's
constant liar spreads the trials of a round) and a round is one sweep per training
scenario, holding the trials of all controllers.

The objective of one run (lower is better; the trial's value is the mean over its runs)::

    J = rms / rms_scale + torque_weight * tau_rms / torque_scale
        + chattering_weight * tv_per_s / chattering_scale          (at most failure_cost)

with ``rms`` the RMS tracking error over all joints and samples (rad), ``tau_rms`` the RMS
torque (N m), ``tv_per_s`` the total variation of the torque per second over t >= 2 s, mean
over joints (N m/s), and a run that diverges (or fails) costing ``failure_cost``.

The tune file (YAML; every field optional)::

    budget: 64                    # trials per controller (the same for all)
    batch: 8                      # trials per controller per round (run in parallel)
    startup_trials: 10            # random trials before TPE models the objective
    sampler: tpe                  # tpe or random
    seed: 0
    relative_range: 4.0           # multipliers log-uniform in [1/4, 4]
    space:                        # the gains tuned per controller
      smc: [k1, k2, lam]
      nnsmc: [k1, k2, lam, q_gain]
      nnsmac: [k1, k2, lam, q_gain]
      afsnc: [k1, k2, phi1, phi2, q_gain]
    training:
      scenarios: [train/a.yaml, train/b.yaml]   # relative to the tune file; or presets
      seeds: [0, 1]
      duration: 6.0               # overrides each scenario's duration (s)
      initial_q_std: 0.02         # per seed: q(0) += N(0, std^2) per joint (rad)
    objective: {rms_scale: 0.01, torque_weight: 0.1, torque_scale: 10.0,
                chattering_weight: 0.1, chattering_scale: 1000.0, failure_cost: 100.0}
    gains_scenario: paper         # the scenario whose tuned gains DIR/best.yaml holds

``DIR`` receives ``tune.json`` (the tune as plain data), ``trials.jsonl`` (one line per
finished trial: controller, number, round, multipliers, value and its terms; the journal
an interrupted tune resumes from), ``rounds/rNNN/`` (the round's trials and its sweeps),
``best.yaml`` (``gains_scenario`` with every controller's best gains: a scenario file that
``run``, ``compare`` and ``evaluate --gains`` read), ``best.json`` and ``tuning.png``.

Resuming (``--resume``): the Optuna study of each controller is rebuilt from
``trials.jsonl`` before every round and its sampler seeded from (seed, round, controller),
so a round's trials depend only on the trials before it: an interrupted tune resumed
asks the same trials as one that was never interrupted, and the interrupted round's
finished runs are not run again.
"""

import copy
import dataclasses
import json
import math
import os
import sys
import time
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.config.params import CONTROLLER_KINDS, check_kind
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.runs import HOOK, reduce_metric

MANIFEST = "tune.json"
TRIALS = "trials.jsonl"
BEST_YAML = "best.yaml"
BEST_JSON = "best.json"
ROUNDS = "rounds"

#: Controller fields a tune may scale (numbers > 0 in every training scenario).
TUNABLE_FIELDS = (
    "k1",
    "k2",
    "lam",
    "phi1",
    "phi2",
    "r",
    "q_gain",
    "width",
    "c_span",
    "xi0",
    "xi_max",
    "boundary",
)
#: The gains each controller's law uses (THEORY.md section 4), tuned by default: the
#: surface and torque gains and the learning rate. Not tuned: the exponent r (the theory
#: fixes it), the network's structure (b, sigma, c_span: the same for the three network
#: controllers), and xi0: with xi constant (the paper's simulation) it only adds to K1,
#: which is tuned.
DEFAULT_SPACE = {
    "smc": ["k1", "k2", "lam"],
    "nnsmc": ["k1", "k2", "lam", "q_gain"],
    "nnsmac": ["k1", "k2", "lam", "q_gain"],
    "afsnc": ["k1", "k2", "phi1", "phi2", "q_gain"],
}
SAMPLERS = ("tpe", "random")
#: The shortest training run: chattering is measured over t >= 2 s.
MIN_DURATION = 3.0


@dataclasses.dataclass
class ObjectiveConfig:
    """The objective of one run (see the module docstring); the same for every controller.

    Attributes:
        rms_scale: RMS tracking error (rad) that counts 1.
        torque_weight: weight of the RMS-torque term.
        torque_scale: RMS torque (N m) that counts 1 before weighting.
        chattering_weight: weight of the chattering term.
        chattering_scale: total variation of torque per second (N m/s) that counts 1.
        failure_cost: cost of a run that diverges or fails (and the cap of any run's J).
    """

    rms_scale: float = 0.01
    torque_weight: float = 0.1
    torque_scale: float = 10.0
    chattering_weight: float = 0.1
    chattering_scale: float = 1000.0
    failure_cost: float = 100.0


@dataclasses.dataclass
class TrainingConfig:
    """Where the trials run.

    Attributes:
        scenarios: presets or scenario YAML paths (relative to the tune file).
        seeds: the seeds of every trial (as a sweep's seeds).
        duration: optional override of each scenario's duration (s, >= 3).
        initial_q_std: std (rad) of the per-seed perturbation of q(0).
    """

    scenarios: typing.List[str] = dataclasses.field(default_factory=lambda: ["paper"])
    seeds: typing.List[int] = dataclasses.field(default_factory=lambda: [0])
    duration: typing.Optional[float] = None
    initial_q_std: float = 0.0


@dataclasses.dataclass
class TuneConfig:
    """A tune file (see the module docstring).

    Attributes:
        budget: trials per controller.
        batch: trials per controller per round.
        startup_trials: random trials before TPE.
        sampler: ``tpe`` or ``random``.
        seed: seed of the samplers.
        relative_range: the multipliers are log-uniform in [1 / it, it].
        space: controller kind -> the fields tuned.
        training: the training scenarios and seeds.
        objective: the objective's weights and scales.
        gains_scenario: the scenario whose tuned gains ``best.yaml`` holds.
    """

    budget: int = 64
    batch: int = 8
    startup_trials: int = 10
    sampler: str = "tpe"
    seed: int = 0
    relative_range: float = 4.0
    # (list, not typing.List, inside the Dict: yaml_load_typed cannot instantiate typing.List)
    space: typing.Dict[str, list[str]] = dataclasses.field(
        default_factory=lambda: copy.deepcopy(DEFAULT_SPACE)
    )
    training: TrainingConfig = dataclasses.field(default_factory=TrainingConfig)
    objective: ObjectiveConfig = dataclasses.field(default_factory=ObjectiveConfig)
    gains_scenario: str = "paper"


# --- loading and checking -------------------------------------------------------------------
def _resolve(name, base_dir):
    """A preset stays a name; a relative path resolves against ``base_dir``."""
    from afsnc_drake.config.scenario import PRESETS

    if name in PRESETS or os.path.isabs(name):
        return name
    candidate = Path(base_dir) / name
    return str(candidate.resolve()) if candidate.is_file() else name


def load_tune(path):
    """Loads and checks a tune file; scenario paths become absolute.

    Args:
        path: the tune YAML file.

    Returns:
        A :class:`TuneConfig`.

    Raises:
        ConfigError: bad YAML, unknown keys or values out of range, naming the field.
    """
    from pydrake.common.yaml import yaml_load_typed

    from afsnc_drake.config.scenario import _yaml_message

    path = Path(path)
    if not path.is_file():
        raise ConfigError("tune", f"no tune file {str(path)!r}")
    # yaml_load_typed merges a mapping into its default: start from an empty space, so
    # that a file's space replaces DEFAULT_SPACE instead of adding to it.
    try:
        cfg = yaml_load_typed(
            schema=TuneConfig,
            data=path.read_text() or "{}",
            defaults=dataclasses.replace(TuneConfig(), space={}),
        )
    except Exception as exc:
        raise ConfigError(f"tune {path}", _yaml_message(exc)) from None
    if not cfg.space:
        cfg.space = copy.deepcopy(DEFAULT_SPACE)
    cfg.training.scenarios = [_resolve(s, path.parent) for s in cfg.training.scenarios]
    cfg.gains_scenario = _resolve(cfg.gains_scenario, path.parent)
    check_tune(cfg)
    return cfg


def _positive(value, field):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ConfigError(field, f"must be a finite number > 0, got {value!r}")


def check_tune(cfg):
    """Checks a :class:`TuneConfig`, including that every training scenario loads and
    validates and that every tuned gain is > 0 in it (a multiplier cannot move a 0).

    Raises:
        ConfigError: naming the first bad field.
    """
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.model.resolve import validate_scenario

    for name, low in (("budget", 1), ("batch", 1), ("startup_trials", 0), ("seed", 0)):
        value = getattr(cfg, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(name, f"must be an integer >= {low}, got {value!r}")
    if cfg.sampler not in SAMPLERS:
        raise ConfigError("sampler", f"must be one of {', '.join(SAMPLERS)}, got {cfg.sampler!r}")
    if not (math.isfinite(cfg.relative_range) and cfg.relative_range > 1):
        raise ConfigError("relative_range", f"must be a number > 1, got {cfg.relative_range}")
    if not cfg.space:
        raise ConfigError("space", "must name at least one controller kind")
    for kind, fields in cfg.space.items():
        check_kind(kind, f"space.{kind}")
        if not fields or len(set(fields)) != len(fields):
            raise ConfigError(f"space.{kind}", "must list distinct gains (at least one)")
        for field in fields:
            if field not in TUNABLE_FIELDS:
                raise ConfigError(
                    f"space.{kind}",
                    f"cannot tune {field!r}; accepted: {', '.join(TUNABLE_FIELDS)}",
                )
    tr = cfg.training
    if not tr.scenarios:
        raise ConfigError("training.scenarios", "must list at least one scenario")
    if not tr.seeds or any(s < 0 for s in tr.seeds) or len(set(tr.seeds)) != len(tr.seeds):
        raise ConfigError("training.seeds", "must be distinct integers >= 0 (at least one)")
    if tr.duration is not None and not (math.isfinite(tr.duration) and tr.duration >= MIN_DURATION):
        raise ConfigError(
            "training.duration",
            f"must be >= {MIN_DURATION:g} s (chattering is measured over t >= 2 s), "
            f"got {tr.duration}",
        )
    if not (math.isfinite(tr.initial_q_std) and tr.initial_q_std >= 0):
        raise ConfigError("training.initial_q_std", f"must be >= 0, got {tr.initial_q_std}")
    for name in ("rms_scale", "torque_scale", "chattering_scale", "failure_cost"):
        _positive(float(getattr(cfg.objective, name)), f"objective.{name}")
    for name in ("torque_weight", "chattering_weight"):
        w = float(getattr(cfg.objective, name))
        if not (math.isfinite(w) and w >= 0):
            raise ConfigError(f"objective.{name}", f"must be a finite number >= 0, got {w}")
    for i, name in enumerate(tr.scenarios + [cfg.gains_scenario]):
        field = f"training.scenarios[{i}]" if i < len(tr.scenarios) else "gains_scenario"
        try:
            sc = load_scenario(name)
            validate_scenario(sc)
        except ConfigError as exc:
            raise ConfigError(field, f"{name}: {exc}") from None
        duration = tr.duration if tr.duration is not None else sc.duration
        if i < len(tr.scenarios) and duration < MIN_DURATION:
            raise ConfigError(field, f"runs {duration:g} s: a training run needs >= 3 s")
        for kind, fields in cfg.space.items():
            params = getattr(sc.controllers, kind)
            for g in fields:
                value = np.asarray(getattr(params, g), dtype=float)
                if not np.all(value > 0):
                    raise ConfigError(
                        f"space.{kind}",
                        f"{g} is {value.tolist()} in {name}: only gains > 0 can be scaled",
                    )


def kinds_of(cfg):
    """The tuned controller kinds, in ladder order."""
    return [k for k in CONTROLLER_KINDS if k in cfg.space]


def _tune_json(cfg):
    from afsnc_drake.studies.sweep import _config_json

    return _config_json(cfg)


# --- the objective --------------------------------------------------------------------------
def run_cost(record, objective):
    """J of one run (see the module docstring) and its terms.

    Args:
        record: a sweep record (with the metrics of :func:`afsnc_drake.studies.runs.run_metrics`).
        objective: an :class:`ObjectiveConfig`.

    Returns:
        (J, terms) with ``terms`` a dict of ``rms``, ``torque`` and ``chattering`` (None
        for a failed run).
    """
    o = objective
    if record["status"] != "ok":
        return float(o.failure_cost), None
    m = record["metrics"]
    terms = {
        "rms": reduce_metric("rms", m["rms"]) / o.rms_scale,
        "torque": o.torque_weight * reduce_metric("tau_rms", m["tau_rms"]) / o.torque_scale,
        "chattering": o.chattering_weight
        * reduce_metric("tv_per_s", m["tv_per_s"])
        / o.chattering_scale,
    }
    total = sum(terms.values())
    if not math.isfinite(total):
        return float(o.failure_cost), None
    return min(float(total), float(o.failure_cost)), terms


def trial_value(records, objective):
    """The value of one trial: the mean J over its runs, with its terms and counts.

    Args:
        records: the sweep records of the trial (every training scenario and seed).
        objective: an :class:`ObjectiveConfig`.

    Returns:
        A dict: ``value``, ``terms`` (mean of each term over the runs that finished),
        ``runs``, ``failures`` (diverged), ``errors`` (other failures).
    """
    costs, terms = [], []
    for r in records:
        j, t = run_cost(r, objective)
        costs.append(j)
        if t is not None:
            terms.append(t)
    return {
        "value": float(np.mean(costs)),
        "terms": {k: float(np.mean([t[k] for t in terms])) for k in terms[0]} if terms else None,
        "runs": len(records),
        "failures": sum(r["status"] == "diverged" for r in records),
        "errors": sum(r["status"] == "error" for r in records),
    }


# --- the journal ----------------------------------------------------------------------------
def read_trials(out):
    """The finished trials in ``out/trials.jsonl`` (a trailing partial line is dropped),
    first record of each (controller, number)."""
    from afsnc_drake.files.outputs import read_jsonl

    seen = {}
    for t in read_jsonl(Path(out) / TRIALS, repair=True):
        seen.setdefault((t["controller"], t["number"]), t)
    return sorted(
        seen.values(), key=lambda t: (CONTROLLER_KINDS.index(t["controller"]), t["number"])
    )


def _round_dir(out, r):
    return Path(out) / ROUNDS / f"r{r:03d}"


def _read_rounds(out):
    rounds = []
    root = Path(out) / ROUNDS
    if root.is_dir():
        for d in sorted(root.iterdir()):
            f = d / "round.json"
            if f.is_file():
                rounds.append(json.loads(f.read_text()))
    return rounds


# --- asking ---------------------------------------------------------------------------------
def _distributions(cfg, kind):
    import optuna

    R = float(cfg.relative_range)
    return {
        g: optuna.distributions.FloatDistribution(1.0 / R, R, log=True) for g in cfg.space[kind]
    }


def _ask(cfg, kind, done, n, round_index):
    """``n`` new trials of ``kind`` from a study rebuilt from its finished trials."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    seed = (cfg.seed * 100_003 + 1000 * round_index + CONTROLLER_KINDS.index(kind)) % 2**31
    if cfg.sampler == "tpe":
        sampler = optuna.samplers.TPESampler(
            seed=seed,
            n_startup_trials=cfg.startup_trials,
            multivariate=True,
            constant_liar=True,
        )
    else:
        sampler = optuna.samplers.RandomSampler(seed=seed)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    dists = _distributions(cfg, kind)
    for t in done:
        study.add_trial(
            optuna.trial.create_trial(params=t["params"], distributions=dists, value=t["value"])
        )
    if not done:  # the first trial of every controller: its scenario gains
        study.enqueue_trial({g: 1.0 for g in dists})
    asked = []
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Optuna's experimental-feature warnings
        for i in range(n):
            trial = study.ask(dists)
            asked.append({"number": len(done) + i, "params": dict(trial.params)})
    return asked


def trial_point(kind, params):
    """The sweep point of one trial: ``scale.controllers.<kind>.<gain>: multiplier``."""
    return {f"scale.controllers.{kind}.{g}": float(m) for g, m in params.items()}


def _label(index, name):
    return f"s{index}-{Path(name).stem}"


def _round_sweeps(cfg, rnd):
    """(label, SweepConfig) per training scenario for a round's trials."""
    from afsnc_drake.studies.sweep import SweepConfig

    kinds = kinds_of(cfg)
    n = len(rnd["trials"][kinds[0]])
    points = [{} for _ in range(n)]
    for kind in kinds:
        for i, t in enumerate(rnd["trials"][kind]):
            points[i].update(trial_point(kind, t["params"]))
    tr = cfg.training
    return [
        (
            _label(j, name),
            SweepConfig(
                scenario=name,
                duration=tr.duration,
                controllers=kinds,
                seeds=list(tr.seeds),
                initial_q_std=tr.initial_q_std,
                points=points,
                true_f=False,
                extra_metrics=HOOK,
            ),
        )
        for j, name in enumerate(tr.scenarios)
    ]


# --- running --------------------------------------------------------------------------------
def _prepare(out, cfg_json, resume):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / MANIFEST
    if resume:
        if manifest.exists() and json.loads(manifest.read_text())["config"] != cfg_json:
            raise ConfigError(
                "--resume",
                f"{out} holds a different tune (its {MANIFEST} differs); use a new --out",
            )
    elif (out / TRIALS).exists() or (out / ROUNDS).exists():
        raise ConfigError(
            "--out", f"{out} holds a tune: pass --resume to continue it, or choose a new folder"
        )
    from afsnc_drake.files.outputs import write_json

    write_json(manifest, {"config": cfg_json})
    return out


def run_tune(
    cfg,
    out,
    resume=False,
    workers=None,
    backend="local",
    scheduler=None,
    progress=True,
    max_rounds=None,
):
    """Runs (or resumes) a tune and writes its trials and best gains into ``out``.

    Args:
        cfg: a :class:`TuneConfig` (see :func:`load_tune`).
        out: output folder.
        resume: continue the tune in ``out``.
        workers: processes per sweep (default: the number of CPUs); 1 runs in this process.
        backend: ``local`` (a process pool per sweep) or ``dask``.
        scheduler: Dask scheduler address; None with ``dask`` starts one LocalCluster for
            the whole tune (its workers keep their diagrams between rounds).
        progress: show a tqdm progress bar (trials).
        max_rounds: stop after this many rounds in this call (None: until the budget is
            spent); for tests of resuming.

    Returns:
        A dict: ``trials`` (finished), ``rounds_now``, ``wall_time_s``, ``best`` (kind ->
        the best trial), ``complete``.
    """
    from afsnc_drake.studies.sweep import _lock, run_sweep

    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ConfigError(
            "tune", "needs Optuna, the optional extra: pip install 'afsnc_drake[tune]'"
        ) from None
    check_tune(cfg)
    kinds = kinds_of(cfg)
    cfg_json = _tune_json(cfg)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    cluster = None
    bar = None
    t0 = time.perf_counter()
    rounds_now = 0
    try:
        out = _prepare(out, cfg_json, resume)
        if backend == "dask" and scheduler is None:
            scheduler, cluster = _start_dask(workers)
        total = cfg.budget * len(kinds)
        if progress:
            from tqdm import tqdm

            bar = tqdm(
                total=total,
                initial=len(read_trials(out)),
                unit="trial",
                file=sys.stderr,
                desc="tune",
            )
        while max_rounds is None or rounds_now < max_rounds:
            done = read_trials(out)
            rounds = _read_rounds(out)
            told = {(t["controller"], t["number"]) for t in done}
            rnd = rounds[-1] if rounds else None
            if rnd is None or all(
                (k, t["number"]) in told for k in kinds for t in rnd["trials"][k]
            ):
                n = min(cfg.budget - sum(t["controller"] == k for t in done) for k in kinds)
                n = min(n, cfg.batch)
                if n <= 0:
                    break
                index = len(rounds)
                rnd = {
                    "round": index,
                    "trials": {
                        k: _ask(cfg, k, [t for t in done if t["controller"] == k], n, index)
                        for k in kinds
                    },
                }
                from afsnc_drake.files.outputs import write_json

                write_json(_round_dir(out, index) / "round.json", rnd)
            _run_round(cfg, out, rnd, told, workers, backend, scheduler, run_sweep)
            rounds_now += 1
            if bar is not None:
                bar.n = len(read_trials(out))
                bar.set_postfix_str(_best_line(cfg, read_trials(out)))
                bar.refresh()
    finally:
        if bar is not None:
            bar.close()
        _stop_dask(cluster)
        lock.close()
    done = read_trials(out)
    complete = all(sum(t["controller"] == k for t in done) >= cfg.budget for k in kinds)
    best = write_best(cfg, out, done) if done else {}
    return {
        "trials": len(done),
        "rounds_now": rounds_now,
        "wall_time_s": time.perf_counter() - t0,
        "best": best,
        "complete": complete,
    }


def _start_dask(workers):
    """A LocalCluster for all the sweeps of a study: its scheduler address and what
    :func:`_stop_dask` closes."""
    from afsnc_drake.studies.sweep import start_local_cluster

    cluster, client = start_local_cluster(workers)
    return cluster.scheduler_address, (cluster, client)


def _stop_dask(cluster):
    """Closes what :func:`_start_dask` started (the client, then the cluster); None:
    nothing was started."""
    if cluster is not None:
        cluster[1].close()
        cluster[0].close()


def _run_round(cfg, out, rnd, told, workers, backend, scheduler, run_sweep):
    """Runs a round's sweeps (resuming any finished runs) and appends its trials."""
    from afsnc_drake.studies.sweep import RESULTS, read_results

    kinds = kinds_of(cfg)
    records = {}
    for label, sweep_cfg in _round_sweeps(cfg, rnd):
        folder = _round_dir(out, rnd["round"]) / label
        run_sweep(
            sweep_cfg,
            folder,
            resume=True,
            workers=workers,
            backend=backend,
            scheduler=scheduler,
            progress=False,
        )
        for r in read_results(folder / RESULTS)[0]:
            records.setdefault((label, r["id"]), r)
    with open(out / TRIALS, "a") as f:
        for kind in kinds:
            for i, t in enumerate(rnd["trials"][kind]):
                if (kind, t["number"]) in told:
                    continue
                mine = {
                    label: [
                        r
                        for (lab, _), r in records.items()
                        if lab == label and r["controller"] == kind and r["point_index"] == i
                    ]
                    for label, _ in _round_sweeps(cfg, rnd)
                }
                every = [r for rs in mine.values() for r in rs]
                entry = {
                    "controller": kind,
                    "number": t["number"],
                    "round": rnd["round"],
                    "params": t["params"],
                    **trial_value(every, cfg.objective),
                    "per_scenario": {
                        label: trial_value(rs, cfg.objective)["value"] for label, rs in mine.items()
                    },
                }
                from afsnc_drake.files.outputs import _jsonable

                f.write(json.dumps(_jsonable(entry)) + "\n")
                f.flush()


def _best_line(cfg, done):
    parts = []
    for kind in kinds_of(cfg):
        values = [t["value"] for t in done if t["controller"] == kind]
        if values:
            parts.append(f"{kind} {min(values):.3g}")
    return ", ".join(parts)


# --- the best gains -------------------------------------------------------------------------
def best_trials(cfg, done):
    """Per kind, the trial of lowest value (the first of equals) and the first trial (the
    scenario gains)."""
    out = {}
    for kind in kinds_of(cfg):
        mine = [t for t in done if t["controller"] == kind]
        if mine:
            best = min(mine, key=lambda t: (t["value"], t["number"]))
            out[kind] = {"best": best, "first": min(mine, key=lambda t: t["number"])}
    return out


def tuned_scenario(base, multipliers):
    """``base`` (a Scenario) with each controller's gains multiplied.

    Args:
        base: a Scenario.
        multipliers: kind -> {field: multiplier}.

    Returns:
        A new Scenario.
    """
    sc = copy.deepcopy(base)
    for kind, fields in multipliers.items():
        params = getattr(sc.controllers, kind)
        for g, m in fields.items():
            setattr(params, g, np.asarray(getattr(params, g), dtype=float) * float(m))
    return sc


def scenario_yaml(sc, header=""):
    """A scenario as YAML that :func:`~afsnc_drake.config.scenario.load_scenario` reads (the
    model path relative to the package when it is one of the package's models)."""
    from pydrake.common.yaml import yaml_dump_typed

    from afsnc_drake.config.scenario import PACKAGE_DIR, Scenario

    sc = copy.deepcopy(sc)
    model = Path(sc.plant.model)
    try:
        sc.plant.model = str(model.resolve().relative_to(PACKAGE_DIR))
    except ValueError:
        pass
    return header + yaml_dump_typed(sc, schema=Scenario)


def write_best(cfg, out, done):
    """Writes ``best.yaml``, ``best.json`` and ``tuning.png`` from the finished trials.

    Returns:
        kind -> {"number", "value", "params", "first_value"}.
    """
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.files.outputs import write_json, write_text

    out = Path(out)
    chosen = best_trials(cfg, done)
    multipliers = {k: v["best"]["params"] for k, v in chosen.items()}
    base = load_scenario(cfg.gains_scenario)
    tuned = tuned_scenario(base, multipliers)
    tuned.name = f"{base.name}-tuned"
    budget_line = (
        f"# budget {cfg.budget} trials per controller ({cfg.sampler}, seed {cfg.seed}); "
        f"multipliers in [1/{cfg.relative_range:g}, {cfg.relative_range:g}] of each gain\n"
    )
    lines = [
        f"# Tuned gains (afsnc-drake tune, THEORY.md section 13) on {cfg.gains_scenario}.\n",
        budget_line,
    ]
    for kind, v in chosen.items():
        b = v["best"]
        mult = ", ".join(f"{g} x{m:.3f}" for g, m in b["params"].items())
        lines.append(
            f"# {kind}: trial {b['number']}, objective {b['value']:.4f} "
            f"(its scenario gains: {v['first']['value']:.4f}); {mult}\n"
        )
    write_text(out / BEST_YAML, scenario_yaml(tuned, "".join(lines)))
    summary = {
        kind: {
            "number": v["best"]["number"],
            "value": v["best"]["value"],
            "params": v["best"]["params"],
            "terms": v["best"]["terms"],
            "first_value": v["first"]["value"],
            "trials": sum(t["controller"] == kind for t in done),
            "at_bound": [
                g
                for g, m in v["best"]["params"].items()
                if abs(math.log(m)) > 0.98 * math.log(cfg.relative_range)
            ],
        }
        for kind, v in chosen.items()
    }
    write_json(
        out / BEST_JSON,
        {
            "gains_scenario": cfg.gains_scenario,
            "budget": cfg.budget,
            "relative_range": cfg.relative_range,
            "space": cfg.space,
            "training": _tune_json(cfg)["training"],
            "objective": _tune_json(cfg)["objective"],
            "controllers": summary,
        },
    )
    _plot_history(out / "tuning.png", cfg, done)
    return summary


def _plot_history(path, cfg, done):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from afsnc_drake.studies.compare import LABELS
    from afsnc_drake.views.plots import STYLE, _save

    fig, ax = plt.subplots(figsize=(7, 4))
    for kind in kinds_of(cfg):
        mine = sorted((t for t in done if t["controller"] == kind), key=lambda t: t["number"])
        if not mine:
            continue
        x = [t["number"] for t in mine]
        y = [t["value"] for t in mine]
        color = STYLE[kind]["color"]
        ax.plot(x, y, ".", color=color, alpha=0.4)
        ax.plot(x, np.minimum.accumulate(y), "-", color=color, label=LABELS[kind])
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective (lower is better)")
    ax.set_title(f"Tuning: {cfg.budget} trials per controller; best so far (line)")
    ax.legend()
    fig.tight_layout()
    _save(fig, path)
