"""The ``pipeinspect`` command line."""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pipeinspect import resources
from pipeinspect.config import flags
from pipeinspect.config.errors import ConfigError, UserError, clip
from pipeinspect.config.loader import load_scenario
from pipeinspect.verification.ltl import PropertyError

if TYPE_CHECKING:
    from pipeinspect.mission.options import RunOptions

SUBCOMMAND_MODULES = [
    "pipeinspect.verification.cli",
    "pipeinspect.training.cli",
    "pipeinspect.imc.cli",
    "pipeinspect.campaign.cli",
    "pipeinspect.campaign.evaluate",
]


FAILED_OUTCOMES = ("link_lost", "error")  # the run folder is complete, but the run did not fly


def run_failed(metrics: dict[str, object]) -> bool:
    """The run did not fly as it should: a failed outcome, or an exception caught mid-mission
    (``metrics.error``; the mission went on, but its results cannot be trusted as a clean run)."""
    return metrics.get("outcome") in FAILED_OUTCOMES or bool(metrics.get("error"))


def run_options(args: argparse.Namespace) -> RunOptions:
    """``pipeinspect run``'s flags as the core's typed options (``--record`` checked against the formats)."""
    from pipeinspect.mission.options import RunOptions
    from pipeinspect.record.sinks import FORMATS

    record = frozenset(x.strip() for x in (args.record or "").split(",") if x.strip())
    unknown = record - FORMATS
    if unknown:
        raise ConfigError(f"--record: unknown format(s) {sorted(unknown)}; expected a comma list of "
                          f"{', '.join(sorted(FORMATS))}")
    return RunOptions(seed=args.seed, out=Path(args.out), perception=args.perception, images=not args.no_images,
                      backend=args.backend, imc_host=args.imc_host, imc_port=args.imc_port,
                      imc_lockstep=args.imc_lockstep, imc_timeout=args.imc_timeout, record=record, plan=args.mission_plan, max_time=args.max_time,
                      progress=not args.quiet, live=args.live, live_port=args.live_port, realtime=args.realtime,
                      fast=not args.reference_loop, detector_model=detector_model(args))


def detector_model(args: argparse.Namespace) -> Path | None:
    """``--model``, checked before any folder is made; only with ``--perception detector``."""
    if args.detector_model is None:
        return None
    from pipeinspect.perception.detector import chosen_model

    return chosen_model(args.detector_model, args.perception, "--perception detector")


def _run(args: argparse.Namespace) -> int:
    from pipeinspect.config import limits

    path = resources.find("scenarios", args.scenario)
    if not path.exists():
        raise ConfigError(f"{args.scenario}: no such scenario file, nor a packaged scenario of that name "
                          f"(packaged: {', '.join(resources.names('scenarios'))})")
    args.scenario = str(path)
    scenario = load_scenario(path, mission=True)
    if args.max_time is not None and args.max_time / scenario.time_step > limits.MAX_STEPS:
        raise ConfigError(f"--max-time: {args.max_time:g} s / time_step {scenario.time_step:g} s is more than "
                          f"{limits.MAX_STEPS:.0e} steps")
    base_dir = Path(args.scenario).resolve().parent
    options = run_options(args)
    if scenario.plan:
        # A fixed plan flies the simulator alone: say so (before any folder is made) rather than drop an option.
        unsupported = [flag for flag, used in (("--backend imc", options.backend != "sim"),
                                               ("--record", bool(options.record)),
                                               ("--plan predefined", options.plan != "adaptive"),
                                               ("--model", options.detector_model is not None)) if used]
        if unsupported:
            raise ConfigError(f"{args.scenario}: has a fixed 'plan:', which flies in the simulator without a tree; "
                              f"{', '.join(unsupported)} cannot apply (remove 'plan:' to fly the mission)")
    out = flags.output_dir(args.out)
    if options.record:  # before anything is written there (the live view's MCAP included)
        from pipeinspect.mission.recording import check_recording_free

        check_recording_free(out, options.record, scenario, options.seed)
    if scenario.plan:
        from pipeinspect.mission.plan_run import run_plan

        metrics = run_plan(scenario, options, base_dir)
    else:
        from pipeinspect.live import live_observers
        from pipeinspect.mission.run import run_mission

        metrics = run_mission(scenario, options, base_dir, observers=live_observers(options))
    from pipeinspect.mission.progress import summary_line

    print(summary_line(metrics, out))
    if run_failed(metrics):
        # 1, as for any run failure (2 stays for input errors); the run folder is complete either way.
        how = (f"ended {metrics.get('outcome')}" if metrics.get("outcome") in FAILED_OUTCOMES
               else f"ended {metrics.get('outcome')} after an error caught mid-mission (see errors.json)")
        print(f"error: run {how}: {clip(str(metrics.get('error')), 300)}", file=sys.stderr)
        return 1
    return 0




def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pipeinspect",
        description="Autonomous underwater pipeline inspection with behaviour trees: fly, verify, train, serve, campaign.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="fly a scenario and write a run folder")
    run.add_argument("scenario", help="scenario YAML file, or a packaged scenario by name (default, curved, …)")
    run.add_argument("--seed", type=flags.SEED, default=0,
                     help="random seed: a run is determined by (scenario, seed) (default 0)")
    run.add_argument("--out", default="runs/latest", help="run folder to write")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--backend", choices=["sim", "imc"], default="sim", help="vehicle backend")
    run.add_argument("--imc-host", default="127.0.0.1", help="DUNE's (or serve-imc's) address (--backend imc)")
    run.add_argument("--imc-port", type=flags.PORT, default=6002, help="its IMC UDP port (default 6002, DUNE's)")
    run.add_argument("--imc-lockstep", action="store_true",
                     help="step the vehicle from the client (needs `serve-imc --lockstep`): load-independent runs")
    run.add_argument("--imc-timeout", type=flags.real(0.1, 3600.0), default=60.0,
                     help="seconds to wait for the vehicle's first EstimatedState (default 60)")
    run.add_argument("--perception", choices=["detector", "oracle"], default="detector",
                     help="detector: the ONNX detector on the simulated sonar; oracle: detections from the truth")
    run.add_argument("--model", default=None, dest="detector_model",
                     help="detector ONNX model for --perception detector (default: the packaged one; "
                          "metrics.json names the file and its digest)")
    run.add_argument("--no-images", action="store_true", help="skip camera rendering (still computes what it sees)")
    run.add_argument("--plan", choices=["adaptive", "predefined"], default="adaptive", dest="mission_plan",
                     help="adaptive: the behaviour tree; predefined: a lawnmower over the whole area, then a Goto pass")
    run.add_argument("--record", default="", help="comma-separated: mimir,rosbag,xtf")
    run.add_argument("--max-time", type=flags.POSITIVE_TIME, default=None, help="simulated-time limit (s)")
    run.add_argument("--live", action="store_true",
                     help="serve the run to Foxglove (WebSocket on 127.0.0.1, see docs/live.md)")
    run.add_argument("--live-port", type=flags.PORT, default=8765, help="port of the live view (default 8765)")
    run.add_argument("--realtime", action="store_true", help="fly at 1x simulated time (for watching live)")
    run.add_argument("--reference-loop", action="store_true",
                     help="step the simulator through the reference loop instead of the fast path (same results)")
    run.set_defaults(func=_run)
    # Sub-commands of the other capabilities register themselves: each module has
    # add_parser(subparsers) that sets func.
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name is not None and name.startswith(err.name):
                continue
            raise
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (UserError, PropertyError) as err:
        print(f"error: {clip(str(err))}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemExit):
        raise
    except (MemoryError, RecursionError) as err:
        print(f"error: input too large to process ({type(err).__name__})", file=sys.stderr)
        return 2
    except Exception as err:  # a bug, not the user's input: say so in one line (PIPEINSPECT_DEBUG=1 re-raises)
        import os

        if os.environ.get("PIPEINSPECT_DEBUG"):
            raise
        print(f"error: internal error, please report it: {type(err).__name__}: {clip(str(err), 300)}",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
