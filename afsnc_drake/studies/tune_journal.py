"""The files of a tune folder read back (see :mod:`afsnc_drake.studies.tune`): the journal
``trials.jsonl`` checked line by line (:func:`read_trials`), the rounds' ``round.json``
(:func:`read_rounds`) and the manifest ``tune.json`` with the hashes of the files the
tune reads (:func:`prepare_tune`), as the sweep checks its own (a damaged line is reported,
kept in ``trials.skipped.txt`` and its trial done again from its round's runs; a folder of
another tune, or of this tune file with a training scenario edited since, is refused)."""

import math
import typing
import warnings
from pathlib import Path

from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import read_journal, read_manifest, repair_journal
from afsnc_drake.studies.tune_config import MANIFEST, ROUNDS, TRIALS, TuneConfig, kinds_of

#: A record of a journal or a round.json as parsed from JSON (Any: the checks below are
#: what establish its shape; an unchecked one may be anything).
Record = typing.Any

#: Where the damaged lines of trials.jsonl are kept.
SKIPPED = "trials.skipped.txt"
#: A stored multiplier may be off its range by this much (its float printed and read).
_SLACK = 1e-9


def _integer(value: object, low: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= low


def check_params(cfg: TuneConfig, kind: str, params: Record) -> None:
    """Raises ValueError unless ``params`` are multipliers of ``kind``'s tuned gains,
    each in [1 / relative_range, relative_range].

    Args:
        cfg: the tune.
        kind: the controller kind whose gains ``params`` scale.
        params: the stored gain -> multiplier (unchecked: anything read from a file).
    """
    if not isinstance(params, dict) or set(params) != set(cfg.space[kind]):
        raise ValueError(f"params must give {', '.join(cfg.space[kind])}")
    high = float(cfg.relative_range) * (1 + _SLACK)
    for g, m in params.items():
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not math.isfinite(m):
            raise ValueError(f"params.{g} is not a number")
        if not 1.0 / high <= m <= high:
            raise ValueError(f"params.{g} = {m:g} is outside [1/{cfg.relative_range:g}, ...]")


def trial_checker(cfg: TuneConfig) -> typing.Callable[[Record], None]:
    """The check of one line of trials.jsonl for the tune ``cfg``: raises ValueError
    unless it is a trial record of one of its controllers, with a number below the
    budget, a round, multipliers in range and a finite value >= 0.

    Args:
        cfg: the tune.
    """
    kinds = kinds_of(cfg)

    def check(record: Record) -> None:
        if not isinstance(record, dict):
            raise ValueError("not an object")
        if record.get("controller") not in kinds:
            raise ValueError(f"controller {record.get('controller')!r} is not tuned here")
        if not _integer(record.get("number"), 0) or record["number"] >= cfg.budget:
            raise ValueError(f"number must be an integer in [0, {cfg.budget})")
        if not _integer(record.get("round"), 0):
            raise ValueError("round must be an integer >= 0")
        check_params(cfg, record["controller"], record.get("params"))
        value = record.get("value")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
            raise ValueError("value must be a number >= 0")
        if not math.isfinite(value):
            raise ValueError("value must be finite")

    return check


def read_trials(
    out: typing.Union[str, Path], cfg: typing.Optional[TuneConfig] = None
) -> list[Record]:
    """The finished trials in ``out/trials.jsonl``, first record of each (controller,
    number), in ladder order.

    Args:
        out: the tune folder.
        cfg: the tune: each line is checked (:func:`trial_checker`) and a damaged one
            left out (:func:`repair_trials` reports and removes it). None: lines are not
            checked and a damaged one raises (a trailing partial line is cut).
    """
    from afsnc_drake.config.params import CONTROLLER_KINDS

    if cfg is None:
        records = read_journal(Path(out) / TRIALS, strict=True, repair=True)[0]
    else:
        records = read_journal(Path(out) / TRIALS, check=trial_checker(cfg), what="trial")[0]
    seen: dict[tuple[str, int], Record] = {}
    for t in records:
        seen.setdefault((t["controller"], t["number"]), t)
    return sorted(
        seen.values(), key=lambda t: (CONTROLLER_KINDS.index(t["controller"]), t["number"])
    )


def round_dir(out: typing.Union[str, Path], index: int) -> Path:
    """The folder of round ``index``.

    Args:
        out: the tune folder.
        index: the round's number (from 0).
    """
    return Path(out) / ROUNDS / f"r{index:03d}"


def _check_round(cfg: TuneConfig, index: int, rnd: Record) -> None:
    """Raises ValueError unless ``rnd`` is round ``index`` of the tune ``cfg``.

    Args:
        cfg: the tune.
        index: the round's number.
        rnd: the content of its round.json (unchecked).
    """
    if not isinstance(rnd, dict) or rnd.get("round") != index:
        raise ValueError(f"not round {index}")
    trials = rnd.get("trials")
    if not isinstance(trials, dict) or set(trials) != set(kinds_of(cfg)):
        raise ValueError(f"trials must be given for {', '.join(kinds_of(cfg))}")
    sizes: set[int] = set()
    for kind, mine in trials.items():
        if not isinstance(mine, list) or not mine:
            raise ValueError(f"trials.{kind} must be a non-empty list")
        sizes.add(len(mine))
        for t in mine:
            if not isinstance(t, dict) or not _integer(t.get("number"), 0):
                raise ValueError(f"trials.{kind}: a trial needs a number")
            check_params(cfg, kind, t.get("params"))
    if len(sizes) != 1:
        raise ValueError("every controller must have the same number of trials")


def read_rounds(out: typing.Union[str, Path], cfg: TuneConfig) -> list[Record]:
    """The rounds of the tune in ``out``, in order: each the content of its round.json,
    or None where that file is missing or is not a round of this tune (reported; the
    round is asked again). Rounds stop at the first missing folder.

    Args:
        out: the tune folder.
        cfg: the tune.
    """
    from afsnc_drake.config.checks import InputWarning

    rounds: list[Record] = []
    while round_dir(out, len(rounds)).is_dir():
        path = round_dir(out, len(rounds)) / "round.json"
        rnd = read_manifest(path)
        try:
            _check_round(cfg, len(rounds), rnd)
        except ValueError as exc:
            warnings.warn(
                InputWarning(
                    "--resume",
                    f"{path} is damaged ({exc}): the round is asked again (the same trials: "
                    "a round depends only on the trials before it)",
                ),
                stacklevel=3,
            )
            rnd = None
        rounds.append(rnd)
    return rounds


def repair_trials(
    out: typing.Union[str, Path], cfg: TuneConfig, rounds: typing.Sequence[Record]
) -> None:
    """Removes from trials.jsonl (into trials.skipped.txt, with a warning each) every
    line that is not a trial of this tune or that disagrees with its round (another
    number or other multipliers), so that its trial is done again from its round's runs.

    Args:
        out: the tune folder.
        cfg: the tune.
        rounds: :func:`read_rounds` of the folder, the damaged ones asked again.
    """
    check = trial_checker(cfg)

    def check_in_round(record: Record) -> None:
        check(record)
        rnd = rounds[record["round"]] if record["round"] < len(rounds) else None
        if rnd is None and record["round"] < len(rounds):
            return  # its round.json is damaged: checked once the round is asked again
        mine = {
            t["number"]: t["params"]
            for t in (rnd or {}).get("trials", {}).get(record["controller"], [])
        }
        if mine.get(record["number"]) != record["params"]:
            raise ValueError(f"not a trial of round {record['round']}")

    path = Path(out) / TRIALS
    if rounds and not path.exists():
        from afsnc_drake.config.checks import InputWarning

        warnings.warn(
            InputWarning(
                "--resume",
                f"{path} is missing: the trials of the {len(rounds)} rounds in {out} are "
                "done again from their runs",
            ),
            stacklevel=3,
        )
    problems = read_journal(path, check=check_in_round, repair=True, what="trial")[1]
    if problems:
        repair_journal(path, problems, Path(out) / SKIPPED, "its trial is done again")
    if path.exists():
        told = {(t["controller"], t["number"]) for t in read_trials(out, cfg)}
        lost = sum(  # in the rounds before the last (the last may just be interrupted)
            (kind, t["number"]) not in told
            for rnd in rounds[:-1]
            if rnd is not None
            for kind, mine in rnd["trials"].items()
            for t in mine
        )
        if lost:
            from afsnc_drake.config.checks import InputWarning

            warnings.warn(
                InputWarning(
                    "--resume",
                    f"{path} lacks {lost} trials of finished rounds (lines cut or lost): "
                    "they are done again from their runs",
                ),
                stacklevel=3,
            )


def prepare_tune(
    out: typing.Union[str, Path],
    cfg_json: typing.Any,  # config_json's plain data (Any: as common.config_json)
    files: dict[str, dict[str, str]],
    resume: bool,
) -> Path:
    """Makes ``out`` ready for the tune: with ``resume``, checks that it holds this tune
    (the same tune file, and the files it reads unchanged: their sha256 in tune.json);
    without, refuses a folder that holds a tune. Writes tune.json either way.

    Args:
        out: the tune folder.
        cfg_json: the tune as plain data.
        files: role -> {"path", "sha256"} of every file the tune's runs read.
        resume: continue the tune in ``out``.

    Raises:
        ConfigError: naming ``--out`` or ``--resume``.

    Returns:
        ``out`` as a Path.
    """
    from afsnc_drake.files.outputs import write_json

    out = Path(out)
    manifest = out / MANIFEST
    if resume:
        old = read_manifest(manifest) if manifest.exists() else {"config": cfg_json}
        if old is None or "config" not in old:
            from afsnc_drake.studies.common import warn_manifest_rewritten

            warn_manifest_rewritten(manifest)
        elif old["config"] != cfg_json:
            raise ConfigError(
                "--resume",
                f"{out} holds a different tune (its {MANIFEST} differs); use a new --out",
            )
        else:
            _check_files(out, old.get("files"), files)
    elif (out / TRIALS).exists() or (out / ROUNDS).exists():
        raise ConfigError(
            "--out", f"{out} holds a tune: pass --resume to continue it, or choose a new folder"
        )
    write_json(manifest, {"config": cfg_json, "files": files})
    return out


def _check_files(out: Path, before: Record, files: dict[str, dict[str, str]]) -> None:
    """Refuses to resume when a file the tune reads changed since it started (a
    tune.json written before the hashes were kept: not checked).

    Args:
        out: the tune folder.
        before: the ``files`` of its old tune.json (unchecked).
        files: role -> {"path", "sha256"} of the files the tune reads now.
    """
    if not isinstance(before, dict):
        return
    for role, info in files.items():
        old = before.get(role)
        old_sha = old.get("sha256") if isinstance(old, dict) else None
        if old_sha != info["sha256"]:
            raise ConfigError(
                "--resume",
                f"the {role} file {info['path']} changed since the tune in {out} started "
                f"(sha256 {str(old_sha)[:12]} -> {info['sha256'][:12]}): its trials would mix "
                "two studies; use a new --out",
            )
