"""``pipeinspect campaign SPEC.yaml --runs N [--workers K] [--engine local|ray] [--address ADDR] --out DIR``."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path
from typing import Any

from pipeinspect.config import flags


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("campaign", help="Monte-Carlo fault-injection campaign (local processes or Ray)")
    p.add_argument("spec", help="campaign spec YAML, or a packaged spec by name (default, smoke, harsh)")
    p.add_argument("--runs", type=flags.integer(1, 1_000_000), default=None,
                   help="number of runs (default: the spec's 'runs')")
    p.add_argument("--workers", type=flags.integer(1, 512), default=None, help="parallel runs (default: CPU count)")
    p.add_argument("--engine", choices=["local", "ray"], default="local",
                   help="local: a process pool on this machine (default); ray: a Ray cluster (--address)")
    p.add_argument("--address", default=None, help="Ray cluster address ('auto' = this node's cluster)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow an --address beyond this host; without --address, a local Ray node on Ray's "
                        "default binding (every interface) instead of loopback")
    p.add_argument("--out", required=True, help="campaign folder (re-run the same command to resume)")
    p.add_argument("--seed", type=flags.SEED, default=None, help="campaign seed (default: the spec's 'seed')")
    p.add_argument("--perception", choices=["oracle", "detector"], default=None,
                   help="override the spec's perception for every run")
    p.add_argument("--model", default=None, dest="detector_model",
                   help="detector ONNX model for detector perception (default: the packaged one)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--calibrate", metavar="RATES.yaml", default=None,
                   help="measure the environment rates of the probabilistic model from the runs' tree logs")
    p.set_defaults(func=run)


def _stop(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    from pipeinspect import resources
    from pipeinspect.campaign.runner import CampaignOptions, run_campaign

    if args.address and args.address != "auto":
        flags.check_bind(args.address.removeprefix("ray://").rsplit(":", 1)[0], args.allow_remote, "--address")
    flags.output_dir(args.out)
    spec = resources.find("campaigns", args.spec)
    opts = CampaignOptions(spec=spec, out=Path(args.out), runs=args.runs,
                           workers=args.workers or os.cpu_count() or 1, engine=args.engine, address=args.address,
                           allow_remote=args.allow_remote,
                           seed=args.seed, perception=args.perception, progress=not args.quiet,
                           keep_run_files="all" if args.calibrate else None,
                           detector_model=Path(args.detector_model) if args.detector_model else None)
    previous = signal.signal(signal.SIGTERM, _stop)  # a kill stops as cleanly as Ctrl-C (summary written)
    try:
        s = run_campaign(opts)
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished runs are in {args.out}/results.csv; run the same command to resume",
              file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    sr, mon = s["success"], s["monitor"]
    print(f"{s['finished']}/{s['runs']} runs in {s['wall_s']} s: success {sr['success']}/{sr['runs']} "
          f"({sr['rate']}), crashed {s['crashed']}, status {s['status']}, monitor violations {mon['violations']} "
          f"(fail-safe {mon['failsafe_violations']})")
    for w in s["failed"][:20]:
        print(f"  failed run {w['index']} ({w['status']}): {w['failure']}\n    {w['reproduce']}")
    print(f"report: {Path(args.out) / 'report.html'} ({Path(args.out) / 'report.md'})")
    if args.calibrate:
        from pipeinspect.campaign.prediction import calibrate_campaign

        calibration = calibrate_campaign(spec, Path(args.out), s["runs"])
        calibration.write(args.calibrate)
        print(f"calibration: {args.calibrate} (runs per fault class: {calibration.runs})")
    return 0 if s["complete"] and s["crashed"] == 0 else 1
