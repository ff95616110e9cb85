"""The outcome of a tune: the best trial of each controller (:func:`best_trials`), the
tuned scenario (:func:`tuned_scenario`) written as ``best.yaml`` with ``best.json`` and the
history figure ``tuning.png`` (:func:`write_best`)."""

import copy
import math
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.core.kinds import get_kind
from afsnc_drake.studies.common import config_json
from afsnc_drake.studies.tune_config import BEST_JSON, BEST_YAML, TuneConfig, kinds_of

if typing.TYPE_CHECKING:  # imported where used at run time, as before
    from afsnc_drake.config.scenario import Scenario

#: A finished trial as read back from trials.jsonl (``controller``, ``number``, ``round``,
#: ``params``, ``value``, ``terms``; Any: JSON values of several types, checked by
#: :func:`afsnc_drake.studies.tune_journal.trial_checker`).
Trial = dict[str, typing.Any]


# --- the best gains -------------------------------------------------------------------------
def best_trials(cfg: TuneConfig, done: typing.Sequence[Trial]) -> dict[str, dict[str, Trial]]:
    """Per kind, the trial of lowest value (the first of equals) and the first trial (the
    scenario gains).

    Args:
        cfg: the tune.
        done: the finished trials.

    Returns:
        kind -> {"best": trial, "first": trial}, for the kinds with a finished trial.
    """
    out = {}
    for kind in kinds_of(cfg):
        mine = [t for t in done if t["controller"] == kind]
        if mine:
            best = min(mine, key=lambda t: (t["value"], t["number"]))
            out[kind] = {"best": best, "first": min(mine, key=lambda t: t["number"])}
    return out


def tuned_scenario(
    base: "Scenario", multipliers: typing.Mapping[str, typing.Mapping[str, float]]
) -> "Scenario":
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


def scenario_yaml(sc: "Scenario", header: str = "") -> str:
    """A scenario as YAML that :func:`~afsnc_drake.config.scenario.load_scenario` reads (the
    model path relative to the package when it is one of the package's models).

    Args:
        sc: the scenario (not changed).
        header: text put before the YAML (comment lines).
    """
    from pydrake.common.yaml import yaml_dump_typed

    from afsnc_drake.config.scenario import PACKAGE_DIR, Scenario

    sc = copy.deepcopy(sc)
    model = Path(sc.plant.model)
    try:
        sc.plant.model = str(model.resolve().relative_to(PACKAGE_DIR))
    except ValueError:
        pass
    return header + yaml_dump_typed(sc, schema=Scenario)


def write_best(
    cfg: TuneConfig, out: typing.Union[str, Path], done: typing.Sequence[Trial]
) -> dict[str, dict[str, typing.Any]]:
    """Writes ``best.yaml``, ``best.json`` and ``tuning.png`` from the finished trials.

    Args:
        cfg: the tune.
        out: the tune folder.
        done: the finished trials (:func:`~afsnc_drake.studies.tune_journal.read_trials`).

    Returns:
        kind -> {"number", "value", "params", "terms", "first_value", "trials",
        "at_bound"} (Any: values of several types, written as JSON).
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
            "training": config_json(cfg)["training"],
            "objective": config_json(cfg)["objective"],
            "controllers": summary,
        },
    )
    _plot_history(out / "tuning.png", cfg, done)
    return summary


def _plot_history(path: Path, cfg: TuneConfig, done: typing.Sequence[Trial]) -> None:
    """Draws each controller's objective per trial and its best so far into ``path``.

    Args:
        path: the PNG file.
        cfg: the tune.
        done: the finished trials.
    """
    from afsnc_drake.views.plots import STYLE, pyplot, save_figure

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    for kind in kinds_of(cfg):
        mine = sorted((t for t in done if t["controller"] == kind), key=lambda t: t["number"])
        if not mine:
            continue
        x = [t["number"] for t in mine]
        y = [t["value"] for t in mine]
        color = STYLE[kind]["color"]
        ax.plot(x, y, ".", color=color, alpha=0.4)
        ax.plot(x, np.minimum.accumulate(y), "-", color=color, label=get_kind(kind).label)
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective (lower is better)")
    ax.set_title(f"Tuning: {cfg.budget} trials per controller; best so far (line)")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
