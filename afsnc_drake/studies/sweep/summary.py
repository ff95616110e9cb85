"""The summary of a sweep folder: per-controller counts and RMS statistics
(:func:`summarize`), written as summary.json, summary.md and rms_distribution.png
(:func:`write_summary`)."""

from pathlib import Path

import numpy as np

from afsnc_drake.studies.sweep.config import RESULTS, SUMMARY_FILES, count_runs
from afsnc_drake.studies.sweep.results import read_results


# --- summary --------------------------------------------------------------------------------
def _first_records(records):
    first = {}
    for r in records:
        first.setdefault(r["id"], r)
    return list(first.values())


def summarize(records, controllers):
    """Per controller: run counts and RMS statistics (per joint) over the ok runs (the
    first record of each run id)."""
    records = _first_records(records)
    out = {}
    for kind in controllers:
        rs = [r for r in records if r.get("controller") == kind]
        ok = [r for r in rs if r["status"] == "ok" and r.get("metrics")]
        entry = {
            "runs": len(rs),
            "ok": len(ok),
            "diverged": sum(r["status"] == "diverged" for r in rs),
            "error": sum(r["status"] == "error" for r in rs),
        }
        if ok:
            rms = np.array([r["metrics"]["rms"] for r in ok], dtype=float)
            entry.update(
                rms_median=np.median(rms, axis=0).tolist(),
                rms_mean=rms.mean(axis=0).tolist(),
                rms_p95=np.percentile(rms, 95, axis=0).tolist(),
                rms_max=rms.max(axis=0).tolist(),
                run_wall_s_median=float(np.median([r["metrics"]["wall_time_s"] for r in ok])),
            )
        out[kind] = entry
    return out


def _fmt(values):
    return " / ".join(f"{v:.4f}" for v in values) if values else "-"


def write_summary(out, cfg):
    """Writes summary.json, summary.md and rms_distribution.png from results.jsonl,
    together (all three or none, replacing an earlier summary).

    Returns:
        (summary, failed): the per-controller summary, and the records of the runs that
        ended as errors.
    """
    from afsnc_drake.files.outputs import staged_folder, write_json, write_text

    out = Path(out)
    records, _ = read_results(out / RESULTS)
    total = count_runs(cfg)
    summary = summarize(records, cfg.controllers)
    ids = [r["id"] for r in records]
    failed = [r for r in _first_records(records) if r["status"] == "error"]
    meta = {
        "runs_total": total,
        "runs_recorded": len(records),
        "runs_unique": len(set(ids)),
        "runs_failed": len(failed),
        "complete": len(set(ids)) == total,
    }
    lines = [
        f"# Sweep summary ({meta['runs_unique']} of {total} runs"
        f"{'' if meta['complete'] else ', incomplete'})",
        "",
        "RMS of the tracking error per joint (rad), over the runs that finished without diverging.",
        "",
        "| controller | runs | ok | diverged | error | RMS median | RMS mean | RMS p95 | RMS max |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind, e in summary.items():
        lines.append(
            f"| {kind} | {e['runs']} | {e['ok']} | {e['diverged']} | {e['error']} "
            f"| {_fmt(e.get('rms_median'))} | {_fmt(e.get('rms_mean'))} | "
            f"{_fmt(e.get('rms_p95'))} | {_fmt(e.get('rms_max'))} |"
        )
    if failed:
        lines += ["", f"Runs that failed ({len(failed)}; the first 20):", ""]
        lines += [f"- `{r['id']}`: {r.get('message')}" for r in failed[:20]]
    with staged_folder(out, SUMMARY_FILES) as stage:
        write_json(stage / "summary.json", {"meta": meta, "controllers": summary})
        write_text(stage / "summary.md", "\n".join(lines) + "\n")
        _plot(stage / "rms_distribution.png", records, cfg.controllers)
    return summary, failed


def _plot(path, records, controllers):
    from afsnc_drake.views.plots import pyplot

    plt = pyplot()
    ok = [r for r in records if r["status"] == "ok" and r.get("metrics")]
    if not ok:
        return
    n = len(ok[0]["metrics"]["rms"])
    fig, axes = plt.subplots(1, n, figsize=(4 * n, 3.5), squeeze=False)
    for j in range(n):
        ax = axes[0, j]
        data = [[r["metrics"]["rms"][j] for r in ok if r["controller"] == k] for k in controllers]
        ax.boxplot([d if d else [np.nan] for d in data])
        ax.set_xticks(range(1, len(controllers) + 1), controllers)
        ax.set_title(f"joint {j + 1}")
        ax.set_ylabel("RMS tracking error (rad)")
        ax.set_yscale("log")
    fig.suptitle(f"RMS distribution over {len(ok)} runs")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
