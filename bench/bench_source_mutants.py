"""What ``pipeinspect verify`` catches of bugs nobody wrote a check for: source mutants of the leaves' code.

Samples ``--mutants`` edits (``pipeinspect.verification.source_mutants``: comparisons, boolean and
arithmetic operators, ``not``, constants, ``Status`` members, deleted statements) from the leaves'
modules, puts each in a copy of the package (hard links, one file rewritten) and runs
``pipeinspect verify --json`` there. A mutant is *killed* when verify fails (a property violated,
a leaf or an input that does not conform, a leaf that raises or never returns), *hangs* past
``--timeout`` (verify itself stuck), or *survives*.
Some survivors are equivalent (a default never used, a bound never reached) or change only how
well the mission flies (how far a correction moves the route), which no verification of the tree
can see; the list printed says which lines they are, to read.

    .venv/bin/python bench/bench_source_mutants.py [--mutants 200] [--seed 1] [--workers 2] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import tempfile
from collections import Counter, defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from rich.progress import Progress

from pipeinspect.verification.source_mutants import source_mutants, verify_mutant

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pipeinspect"
LEAF_MODULES = ("mission/behaviours/actions.py", "mission/behaviours/conditions.py", "mission/behaviours/topics.py",
                "mission/behaviours/base.py")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mutants", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=180.0, help="s per verify run; longer counts as a hang")
    ap.add_argument("--modules", nargs="*", default=list(LEAF_MODULES), help="paths under pipeinspect/")
    ap.add_argument("--out", type=Path, default=None, help="write every mutant's verdict here (JSON)")
    args = ap.parse_args()
    pool = [(rel, m) for rel in args.modules for m in source_mutants((PACKAGE / rel).read_text())]
    sample = random.Random(args.seed).sample(pool, min(args.mutants, len(pool)))
    print(f"{len(pool)} source mutants in {len(args.modules)} modules; {len(sample)} sampled (seed {args.seed}), "
          f"{args.workers} at a time")
    results: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp, Progress() as progress, ThreadPoolExecutor(args.workers) as ex:
        task = progress.add_task("verify on mutants", total=len(sample))
        slots = [Path(tmp) / f"slot{k}" for k in range(len(sample))]

        def one(k: int) -> dict[str, object]:
            rel, mutant = sample[k]
            result = verify_mutant(PACKAGE, rel, mutant, slots[k], args.timeout)
            shutil.rmtree(slots[k], ignore_errors=True)
            progress.advance(task)
            return result

        results = list(ex.map(one, range(len(sample))))
    counts = Counter(str(r["verdict"]) for r in results)
    by_module: dict[str, Counter[str]] = defaultdict(Counter)
    for r in results:
        by_module[str(r["module"])][str(r["verdict"])] += 1
    for rel, c in sorted(by_module.items()):
        n = sum(c.values())
        print(f"  {rel:36s} {n:4d} mutants: killed {c['killed']:4d}  hangs {c['hangs']:3d}  survived {c['survived']:4d}"
              f"  ({(c['killed'] + c['hangs']) / n:.0%} caught)")
    n = len(results)
    print(f"caught {counts['killed'] + counts['hangs']} of {n} ({(counts['killed'] + counts['hangs']) / max(n, 1):.1%}): "
          f"killed {counts['killed']}, hangs {counts['hangs']}, survived {counts['survived']}")
    flights_only = [r for r in results if r["verdict"] == "killed" and r.get("by") == ["flights"]]
    rest = counts["killed"] + counts["hangs"] - len(flights_only)
    print(f"without the acceptance flights: caught {rest} of {n} ({rest / max(n, 1):.1%}); the flights alone caught "
          f"{len(flights_only)} more:")
    for r in flights_only:
        print(f"  {r['module']} {r['mutant']}: {r['why']}")
    print("survivors:")
    for r in results:
        if r["verdict"] == "survived":
            print(f"  {r['module']} {r['mutant']}")
    if args.out is not None:
        args.out.write_text(json.dumps({"seed": args.seed, "modules": args.modules, "pool": len(pool),
                                        "counts": dict(counts), "results": results}, indent=2))


if __name__ == "__main__":
    main()
