"""The full generated test of the command line's contract (tests/helpers/fuzz_cli.py explains the
contract and the documents; tests/contract/test_fuzz_cli.py is its smoke-size version in the suite).

Usage::

    python benchmarks/fuzz_cli.py --documents 4000 --json benchmarks/fuzz_results.json

It generates ``--documents`` scenario documents (each run by ``run`` or, one in four,
``compare``) and a quarter as many sweep documents (run by ``sweep`` with one real worker
process each), counts the outcomes and lists every document that broke the contract
(outcome other than exit 0, 2 or 3), with its text. Unlike the smoke test it is not
derandomized: ``--seed`` chooses the documents (default: a new seed, printed).
"""

import argparse
import collections
import json
import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from helpers.fuzz_cli import check_document, scenario_documents, scratch, sweep_documents
from hypothesis import HealthCheck, given, settings
from hypothesis import seed as with_seed
from hypothesis import strategies as st

KEPT = ("exit 0", "exit 2", "exit 3")


def fuzz(strategy, command_strategy, count, seed, bound, log):
    """Runs ``count`` generated documents; returns (Counter of outcomes, broken list)."""
    counts = collections.Counter()
    broken = []

    @with_seed(seed)
    @settings(
        max_examples=count,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(text=strategy, command=command_strategy)
    def one(text, command):
        with scratch() as folder:
            outcome, detail = check_document(text, command, folder, bound=bound)
        counts[(command, outcome)] += 1
        if outcome not in KEPT:
            broken.append({"command": command, "outcome": outcome, "detail": detail, "text": text})
            print(f"BROKEN {command} {outcome}: {detail}", file=log, flush=True)
        total = sum(counts.values())
        if total % 250 == 0:
            print(f"{total} documents: {dict(counts)}", file=log, flush=True)

    one()
    return counts, broken


def main(argv=None):
    """Runs the fuzz and prints (or writes) its counts.

    Args:
        argv: command-line arguments (None: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--documents", type=int, default=4000, help="scenario documents")
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--bound", type=float, default=60.0, help="seconds per document")
    parser.add_argument("--json", help="write the counts and broken documents here")
    args = parser.parse_args(argv)
    seed = args.seed if args.seed is not None else random.randrange(2**31)
    print(f"seed {seed}", file=sys.stderr)
    t0 = time.perf_counter()
    runs = st.sampled_from(["run", "run", "run", "compare"])
    scenario_counts, broken = fuzz(
        scenario_documents(), runs, args.documents, seed, args.bound, sys.stderr
    )
    sweep_counts, sweep_broken = fuzz(
        sweep_documents(),
        st.just("sweep"),
        max(1, args.documents // 4),
        seed + 1,
        args.bound,
        sys.stderr,
    )
    counts = scenario_counts + sweep_counts
    result = {
        "seed": seed,
        "documents": sum(counts.values()),
        "wall_s": round(time.perf_counter() - t0, 1),
        "outcomes": {f"{c} {o}": n for (c, o), n in sorted(counts.items())},
        "broken": broken + sweep_broken,
    }
    text = json.dumps(result, indent=1)
    if args.json:
        Path(args.json).write_text(text + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "broken"}, indent=1))
    return 1 if result["broken"] else 0


if __name__ == "__main__":
    sys.exit(main())
