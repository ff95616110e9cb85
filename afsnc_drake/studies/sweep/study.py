"""The study of a sweep: the sweep file loaded (:func:`load_sweep`), its scenario and every
parameter value checked against the model once, the files it reads and its id
(:class:`Study`, :func:`study_of`), and a parameter set in a scenario (:func:`with_value`)."""

import copy
import dataclasses
import hashlib
import json
import os
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.config import checks
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import config_json
from afsnc_drake.studies.sweep.config import (
    MAX_CHECKED_POINTS,
    SCALE_PREFIX,
    SweepConfig,
    check_sweep,
    parameter_points,
    parse_key,
)


@dataclasses.dataclass
class Study:
    """A checked sweep: its configuration, the resolved base scenario and the files it
    reads, with their hashes.

    Attributes:
        config: the configuration as plain data (what workers get).
        resolved: the :class:`~afsnc_drake.config.resolved.ResolvedScenario` of the scenario
            with the sweep's duration.
        files: role -> {"path", "sha256"} of every file the study reads.
        study_id: a hash of the configuration and the files' hashes.
    """

    config: dict
    resolved: object
    files: dict
    study_id: str


def _sha256(path):
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def study_of(cfg: SweepConfig) -> "Study":
    """Checks the sweep's scenario (with its duration) against the model, and every value
    of every parameter in the field it sets; returns the :class:`Study` (cached on
    ``cfg`` while its configuration is unchanged)."""
    config = config_json(cfg)
    cached = getattr(cfg, "_checked_study", None)
    if cached is not None and cached.config == config:
        return cached
    from afsnc_drake.config.scenario import PRESET_DIR, PRESETS
    from afsnc_drake.model.resolve import resolve_scenario

    scenario = load_base_scenario(config)
    resolved = resolve_scenario(scenario)
    _check_values(cfg, scenario, resolved)
    scenario_file = (
        PRESET_DIR / f"{cfg.scenario}.yaml" if cfg.scenario in PRESETS else Path(cfg.scenario)
    )
    files = {"scenario": scenario_file, "model": Path(resolved.plant.model)}
    for kind, params in resolved.controllers.items():
        if params.initial_weights is not None:
            files[f"controllers.{kind}.initial_weights"] = Path(params.initial_weights)
    files = {role: {"path": str(p), "sha256": _sha256(p)} for role, p in files.items()}
    digest = hashlib.sha256(
        json.dumps(
            {"config": config, "files": {r: f["sha256"] for r, f in files.items()}}, sort_keys=True
        ).encode()
    ).hexdigest()[:16]
    study = Study(config, resolved, files, digest)
    cfg._checked_study = study
    return study


def load_base_scenario(config: dict) -> typing.Any:
    """The sweep's scenario (``config["scenario"]``) with its ``duration`` applied; a
    ConfigError of the scenario names the sweep's field."""
    from afsnc_drake.config.scenario import load_scenario

    try:
        scenario = load_scenario(config["scenario"])
    except ConfigError as exc:
        if exc.field == "scenario":
            raise ConfigError("scenario", exc.message) from None
        raise ConfigError(exc.field, f"{exc.message} (in the sweep's scenario)") from None
    if config["duration"] is not None:
        scenario.duration = float(config["duration"])
    return scenario


def with_value(
    scenario: typing.Any, kind: str, key: str, value: float
) -> typing.Optional[typing.Any]:
    """``scenario`` (a copy) with the parameter ``key`` set to ``value`` for a ``kind`` run
    (None when the key does not apply to that kind)."""
    target, only_kind, field = parse_key(key)
    scale = isinstance(key, str) and key.startswith(SCALE_PREFIX)
    sc = copy.deepcopy(scenario)
    if target == "controller":
        if only_kind is not None and only_kind != kind:
            return None
        params = getattr(sc.controllers, kind)
        if scale:  # the scenario's own value (per joint) times the multiplier
            value = np.asarray(getattr(params, field), dtype=float) * float(value)
        setattr(
            params,
            field,
            int(round(float(value))) if field == "num_centers" else np.array(value, float),
        )
        return sc
    dist = sc.disturbance
    names = [f.name for f in dataclasses.fields(dist)] if dataclasses.is_dataclass(dist) else []
    if field not in names:
        raise ConfigError(
            key,
            f"the scenario's disturbance ({type(dist).__name__}) has no field {field}"
            + (f"; its fields: {', '.join(names)}" if names else ""),
        )
    old = getattr(dist, field)
    if scale:
        new = np.asarray(old, dtype=float) * float(value)
        new = new if np.ndim(old) else type(old)(new)
    else:
        new = np.full(np.shape(old), float(value)) if np.ndim(old) else type(old)(value)
    setattr(dist, field, new)
    return sc


def _resolve_for(scenario, kind, resolved):
    """The run's controller and disturbance resolved (the sections a parameter sets)."""
    from afsnc_drake.config.params import resolve_params
    from afsnc_drake.config.resolve import resolve_disturbance
    from afsnc_drake.loop.parts import controller_params

    n = resolved.num_joints
    params = controller_params(scenario.controllers, kind, resolved.faults.torque_limit)
    resolve_params(params, n, f"controllers.{kind}")
    resolve_disturbance(scenario.disturbance, n, resolved.duration)


def _check_values(cfg, scenario, resolved):
    """Every grid value and both ends of every random range, each alone in the field it
    sets; then every point (up to :data:`MAX_CHECKED_POINTS`) as a whole."""
    singles = [(f"grid.{k}", k, float(v)) for k, vs in cfg.grid.items() for v in vs]
    for key, rng in cfg.random.parameters.items():
        for end in ("low", "high"):
            singles.append((f"random.parameters.{key}.{end}", key, float(getattr(rng, end))))
    for path, key, value in singles:
        field = key.split(".")[-1]
        for kind in cfg.controllers:
            try:
                sc = with_value(scenario, kind, key, value)
                if sc is not None:
                    _resolve_for(sc, kind, resolved)
            except ConfigError as exc:
                own = exc.field == key or exc.field.endswith(f".{field}")
                detail = exc.message if own else f"{exc.field}: {exc.message}"
                raise ConfigError(path, f"value {value:g}: {detail}") from None
    if not cfg.grid and not cfg.random.count:
        return
    for i, point in enumerate(parameter_points(cfg)[:MAX_CHECKED_POINTS]):
        if len(point) < 2:
            break  # single parameters were checked above
        for kind in cfg.controllers:
            sc = scenario
            for key, value in point.items():
                sc = with_value(sc, kind, key, value) or sc
            try:
                _resolve_for(sc, kind, resolved)
            except ConfigError as exc:
                shown = ", ".join(f"{k}: {v:g}" for k, v in point.items())
                raise ConfigError(
                    exc.field, f"{exc.message} (at sweep point {i}: {shown})"
                ) from None


# --- loading and checking ---------------------------------------------------------------------
def load_sweep(path):
    """Loads and checks a sweep file (see the module docstring for what is checked); the
    scenario path becomes absolute.

    Raises:
        ConfigError: bad YAML, unknown keys, values out of range or a scenario that does
            not resolve, naming the field.
    """
    from afsnc_drake.config.loader import FileKind, load_yaml_file
    from afsnc_drake.config.scenario import PRESETS

    path = Path(path)
    if not path.is_file():
        raise ConfigError("sweep", f"no sweep file {checks.describe(str(path))}")
    cfg = load_yaml_file(path, SweepConfig, kind=FileKind("sweep"), defaults=SweepConfig())
    if cfg.scenario not in PRESETS and not os.path.isabs(cfg.scenario):
        candidate = path.parent / cfg.scenario
        if candidate.is_file():
            cfg.scenario = str(candidate.resolve())
    check_sweep(cfg)
    study_of(cfg)  # the scenario and every value, against the model
    return cfg
