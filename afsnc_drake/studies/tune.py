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
sweep machinery (:func:`afsnc_drake.studies.sweep.run.run_sweep`: a process pool or Dask,
every finished run on disk at once). Trials are asked in rounds of ``batch`` per
controller (Optuna's constant liar spreads the trials of a round) and a round is one sweep
per training scenario, holding the trials of all controllers.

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

import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from afsnc_drake.config.params import CONTROLLER_KINDS
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import (
    RunnerOptions,
    check_sweeps,
    config_json,
    study_session,
)
from afsnc_drake.studies.runs import HOOK, reduce_metric
from afsnc_drake.studies.tune_best import write_best
from afsnc_drake.studies.tune_config import TRIALS, check_tune, kinds_of
from afsnc_drake.studies.tune_journal import (
    prepare_tune,
    read_rounds,
    read_trials,
    repair_trials,
    round_dir,
)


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
    from afsnc_drake.studies.sweep.config import SweepConfig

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


def check_training_runs(cfg):
    """Checks the training runs as their sweeps will (a round of one trial of multipliers
    1), before the tune writes anything; the fields named are the tune file's
    (``training.duration``, ``training.seeds[i]``, ``training.initial_q_std``).

    Raises:
        ConfigError: naming the tune file's field.
    """
    tr = cfg.training
    one = {"round": 0, "trials": {k: [{"number": 0, "params": {}}] for k in kinds_of(cfg)}}

    def rename(index, field):
        if field in ("duration", "control_period") and tr.duration is not None:
            return "training.duration"
        if field.split("[")[0] in ("seeds", "initial_q_std"):
            return f"training.{field}"
        return f"training.scenarios[{index}]: {field}"

    check_sweeps(_round_sweeps(cfg, one), rename)


# --- running --------------------------------------------------------------------------------
def run_tune(
    cfg,
    out,
    resume=False,
    workers=None,
    backend="local",
    scheduler=None,
    progress=True,
    max_rounds=None,
    options=None,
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
        options: ``workers``, ``backend``, ``scheduler`` and ``progress`` as one
            :class:`~afsnc_drake.studies.common.RunnerOptions` (instead of the keywords).

    Returns:
        A dict: ``trials`` (finished), ``rounds_now``, ``wall_time_s``, ``best`` (kind ->
        the best trial), ``complete``.
    """
    from afsnc_drake.studies.sweep.run import run_sweep

    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ConfigError(
            "tune", "needs Optuna, the optional extra: pip install 'afsnc_drake[tune]'"
        ) from None
    from afsnc_drake.config.paths import validate_output_folder

    validate_output_folder(out)  # before Path(out): Path("") is the current folder
    options = RunnerOptions.of(options, workers, backend, scheduler, progress).check()
    check_tune(cfg)
    check_training_runs(cfg)
    kinds = kinds_of(cfg)
    cfg_json = config_json(cfg)
    files = training_files(cfg)
    out = Path(out)
    t0 = time.perf_counter()
    rounds_now = 0
    with study_session(out, options) as session:
        prepare_tune(out, cfg_json, files, resume)
        rounds = read_rounds(out, cfg)
        repair_trials(out, cfg, rounds)
        session.start_cluster()
        total = cfg.budget * len(kinds)
        bar = session.progress_bar(total, "trial", "tune", initial=len(read_trials(out, cfg)))
        while max_rounds is None or rounds_now < max_rounds:
            done = read_trials(out, cfg)
            told = {(t["controller"], t["number"]) for t in done}
            # the first round whose trials are not all in the journal (a damaged line, a
            # journal cut or gone: its trials are done again from its sweeps' runs)
            index = next(
                (i for i, r in enumerate(rounds) if r is None or not _told(r, told, kinds)),
                len(rounds),
            )
            if index == len(rounds) or rounds[index] is None:
                earlier = [t for t in done if t["round"] < index]
                n = min(cfg.budget - sum(t["controller"] == k for t in earlier) for k in kinds)
                n = min(n, cfg.batch)
                if n <= 0:
                    break
                rnd = {
                    "round": index,
                    "trials": {
                        k: _ask(cfg, k, [t for t in earlier if t["controller"] == k], n, index)
                        for k in kinds
                    },
                }
                from afsnc_drake.files.outputs import write_json

                write_json(round_dir(out, index) / "round.json", rnd)
                if index < len(rounds):  # a damaged round.json asked again
                    rounds[index] = rnd
                    repair_trials(out, cfg, rounds)
                    done = read_trials(out, cfg)
                    told = {(t["controller"], t["number"]) for t in done}
                else:
                    rounds.append(rnd)
            _run_round(cfg, out, rounds[index], told, session.sweep_options(), run_sweep)
            now = {(t["controller"], t["number"]) for t in read_trials(out, cfg)}
            if not _told(rounds[index], now, kinds):
                raise RuntimeError(f"round {index} did not record its trials in {TRIALS}")
            rounds_now += 1
            if bar is not None:
                bar.n = len(read_trials(out, cfg))
                bar.set_postfix_str(_best_line(cfg, read_trials(out, cfg)))
                bar.refresh()
    done = read_trials(out, cfg)
    complete = all(sum(t["controller"] == k for t in done) >= cfg.budget for k in kinds)
    best = write_best(cfg, out, done) if done else {}
    return {
        "trials": len(done),
        "rounds_now": rounds_now,
        "wall_time_s": time.perf_counter() - t0,
        "best": best,
        "complete": complete,
    }


def _told(rnd, told, kinds):
    """Whether every trial of the round ``rnd`` is in ``told`` ((kind, number) pairs)."""
    return all((k, t["number"]) in told for k in kinds for t in rnd["trials"][k])


def training_files(cfg):
    """role -> {"path", "sha256"} of every file the training runs read (each training
    scenario's file, its model, its warm-start weights), as their sweeps hash them:
    what ``tune.json`` keeps so that a resumed tune refuses an edited file."""
    from afsnc_drake.studies.sweep.study import study_of

    one = {"round": 0, "trials": {k: [{"number": 0, "params": {}}] for k in kinds_of(cfg)}}
    return {
        f"training.scenarios[{j}] {role}": info
        for j, (_, sweep_cfg) in enumerate(_round_sweeps(cfg, one))
        for role, info in study_of(sweep_cfg).files.items()
    }


def _run_round(cfg, out, rnd, told, options, run_sweep):
    """Runs a round's sweeps (resuming any finished runs) and appends its trials."""
    from afsnc_drake.studies.sweep.config import RESULTS
    from afsnc_drake.studies.sweep.results import read_results

    kinds = kinds_of(cfg)
    records = {}
    for label, sweep_cfg in _round_sweeps(cfg, rnd):
        folder = round_dir(out, rnd["round"]) / label
        run_sweep(sweep_cfg, folder, resume=True, options=options)
        for r in read_results(folder / RESULTS)[0]:
            records.setdefault((label, r["id"]), r)
    _warn_errors(cfg, rnd, records)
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
                from afsnc_drake.files.outputs import jsonable

                f.write(json.dumps(jsonable(entry)) + "\n")
                f.flush()


def _warn_errors(cfg, rnd, records):
    """Warns (one line) when runs of the round ended in an error rather than a divergence
    (a multiplier that makes a gain break a rule of the controller's fields, say): they
    cost failure_cost like a diverged run, but say nothing of the controller."""
    from afsnc_drake.config.checks import InputWarning
    from afsnc_drake.studies.sweep.config import RESULTS

    errors = [r for r in records.values() if r["status"] == "error"]
    if errors:
        first = errors[0]
        warnings.warn(
            InputWarning(
                "tune",
                f"round {rnd['round']}: {len(errors)} of {len(records)} runs ended in an error, "
                f"not a divergence (status error in {RESULTS}), each counted at failure_cost "
                f"{cfg.objective.failure_cost:g}; the first, {first['id']}: "
                f"{first.get('message')}",
            ),
            stacklevel=3,
        )


def _best_line(cfg, done):
    parts = []
    for kind in kinds_of(cfg):
        values = [t["value"] for t in done if t["controller"] == kind]
        if values:
            parts.append(f"{kind} {min(values):.3g}")
    return ", ".join(parts)
