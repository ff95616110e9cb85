"""The files of a sweep folder: ``results.jsonl`` read with its damage reported
(:func:`read_results`) and repaired, ``sweep.json`` (the manifest) and the checks that a
resumed folder holds this study (:func:`prepare_out`)."""

import json
import typing
import warnings
from pathlib import Path

from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import read_journal, repair_journal
from afsnc_drake.studies.sweep.config import MANIFEST, MANIFEST_VERSION, RESULTS, SKIPPED
from afsnc_drake.studies.sweep.study import Study


# --- results file ---------------------------------------------------------------------------
def read_results(path):
    """Reads results.jsonl, tolerating damage.

    Args:
        path: the file.

    Returns:
        (records, problems): the records that parse, and (line number, reason, raw line)
        for every line that does not (a garbled line, or a last line cut by an
        interrupted write).
    """
    return read_journal(path, check=_check_run_record)


def _check_run_record(record):
    """Raises ValueError unless ``record`` is a run record (an id and a status)."""
    if not isinstance(record, dict) or not isinstance(record.get("id"), str):
        raise ValueError("not a run record")
    if record.get("status") not in ("ok", "diverged", "error"):
        raise ValueError("no status")


def _repair_results(out, problems):
    """Rewrites results.jsonl without its damaged lines, which are appended to
    results.skipped.txt (so that nothing is destroyed), warning about each."""
    repair_journal(out / RESULTS, problems, out / SKIPPED, "its run is done again", stacklevel=4)


def _manifest(study):
    return {
        "version": MANIFEST_VERSION,
        "study": study.study_id,
        "config": study.config,
        "files": study.files,
    }


def _read_manifest(path):
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or "config" not in data:
            raise ValueError("no config")
        return data
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _check_same_study(out, old, study, records):
    """Refuses to resume a folder of another study (ConfigError naming ``--resume``)."""
    from afsnc_drake.config.checks import InputWarning

    if old is None:
        ids = {r.get("study") for r in records}
        if ids and ids != {study.study_id}:
            raise ConfigError(
                "--resume",
                f"{out / MANIFEST} is missing or damaged and the results in {out} are not all "
                "of this study (their study ids differ): use a new --out",
            )
        if records:
            warnings.warn(
                InputWarning(
                    "--resume",
                    f"{out / MANIFEST} was missing or damaged; every record in {out / RESULTS} "
                    "is of this study, so it is written again",
                ),
                stacklevel=3,
            )
        return
    if old.get("study") == study.study_id:
        return
    if old.get("config") != study.config:
        raise ConfigError(
            "--resume",
            f"{out} holds the results of a different sweep (its sweep.json differs); "
            "use a new --out",
        )
    for role, info in study.files.items():
        before = (old.get("files") or {}).get(role)
        if before is None or before.get("sha256") != info["sha256"]:
            raise ConfigError(
                "--resume",
                f"the {role} file {info['path']} changed since the sweep in {out} started "
                f"(sha256 {str((before or {}).get('sha256'))[:12]} -> {info['sha256'][:12]}): "
                "its results would mix two studies; use a new --out",
            )
    raise ConfigError("--resume", f"{out} holds the results of another study; use a new --out")


def prepare_out(out: typing.Union[str, Path], study: Study, resume: bool) -> tuple:
    """Makes ``out`` ready for ``study``: with ``resume``, checks that it holds this study
    and repairs a damaged results.jsonl; without, refuses a folder that holds a sweep.
    Writes sweep.json either way.

    Returns:
        (the folder as a Path, the records already there).

    Raises:
        ConfigError: naming ``--out`` or ``--resume``.
    """
    from afsnc_drake.files.outputs import write_json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = out / RESULTS
    if resume:
        records, problems = read_results(results)
        _check_same_study(out, _read_manifest(out / MANIFEST), study, records)
        if problems:
            _repair_results(out, problems)
    else:
        if (results.exists() and results.stat().st_size > 0) or (out / MANIFEST).exists():
            raise ConfigError(
                "--out",
                f"{out} holds a sweep: pass --resume to continue it, or choose a new folder",
            )
        records = []
        results.write_text("")
    write_json(out / MANIFEST, _manifest(study))
    return out, records
