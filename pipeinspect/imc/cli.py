"""``pipeinspect serve-imc SCENARIO``: the built-in simulator as a DUNE-like IMC node."""

from __future__ import annotations

import argparse
import logging
import signal
import threading
from pathlib import Path
from typing import Any

from pipeinspect import resources
from pipeinspect.config import flags
from pipeinspect.config.errors import ConfigError
from pipeinspect.config.loader import load_scenario
from pipeinspect.imc.ports import DISCOVERY_PORTS


def _ports(text: str) -> tuple[int, ...]:
    """``30100-30104`` or ``30100,30102``."""
    try:
        if "-" in text:
            lo, hi = (int(p) for p in text.split("-", 1))
            ports = tuple(range(lo, hi + 1))
        else:
            ports = tuple(int(p) for p in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"bad port list {text!r}: use 30100-30104 or 30100,30101") from err
    if not ports or any(not 0 < p < 65536 for p in ports):
        raise argparse.ArgumentTypeError(f"bad port list {text!r}")
    return ports


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("serve-imc", help="serve the simulator as an IMC node that behaves like DUNE")
    p.add_argument("scenario", help="scenario YAML file, or a packaged scenario by name (default, curved, …)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind and announce (default loopback)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host other than loopback (the simulator can then be commanded from the network)")
    p.add_argument("--port", type=flags.PORT_OR_ANY, default=6002, help="IMC UDP port (DUNE's is 6002; 0 = any free)")
    p.add_argument("--seed", type=flags.SEED, default=0, help="simulator seed: with the scenario it fixes the run")
    p.add_argument("--speedup", type=flags.real(0.0, 1000.0, lo_open=True), default=1.0,
                   help="simulated seconds per wall second (0 < speedup <= 1000)")
    p.add_argument("--announce-ports", type=_ports, default=DISCOVERY_PORTS,
                   help="discovery ports Announces go to (default 30100-30104)")
    p.add_argument("--announce-period", type=flags.real(0.05, 3600.0), default=10.0,
                   help="seconds between Announces")
    p.add_argument("--client-timeout", type=flags.real(0.1, 86400.0), default=30.0,
                   help="stop sending to a client silent for this long (s)")
    p.add_argument("--lockstep", action="store_true",
                   help="advance only when the client asks (`run --imc-lockstep`), not on the wall clock")
    p.add_argument("--imc-id", type=flags.integer(1, 0xFFFE), default=None, help="our IMC system id")
    p.add_argument("--verbose", action="store_true", help="log at INFO level instead of WARNING")
    p.set_defaults(func=run)

    d = subparsers.add_parser("dune-config", help="write a DUNE bathymetry and config that start lauv-simulator-1 "
                                                  "at the scenario, over its seabed")
    d.add_argument("scenario", help="scenario YAML file")
    d.add_argument("--out", required=True, help="folder to write (laid out like DUNE's user/etc)")
    d.add_argument("--spacing", type=float, default=10.0, help="bathymetry grid spacing, m (default 10)")
    d.add_argument("--margin", type=float, default=300.0, help="bathymetry beyond the mission's extent, m")
    d.set_defaults(func=dune_config)


def run(args: argparse.Namespace) -> int:
    from pipeinspect.imc.server import SERVER_ID, ImcSimServer

    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    flags.check_bind(args.host, args.allow_remote)
    args.scenario = str(resources.find("scenarios", args.scenario))  # a file, or a packaged scenario by name
    scenario = load_scenario(args.scenario)
    server = ImcSimServer(
        scenario, args.seed, args.host, args.port, args.speedup,
        base_dir=Path(args.scenario).resolve().parent,
        imc_id=SERVER_ID if args.imc_id is None else args.imc_id,
        announce_ports=args.announce_ports, announce_period=args.announce_period,
        client_timeout=args.client_timeout, lockstep=args.lockstep,
    )
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    try:
        server.start()
    except OSError as err:
        raise ConfigError(f"--host/--port: cannot bind UDP {args.host[:60]}:{args.port} "
                          f"({err.strerror or err}; is another serve-imc or DUNE using it?)") from None
    with server:
        print(f"serve-imc: {scenario.name} as 0x{server.imc_id:04X} on {args.host}:{server.port} "
              f"(discovery {server.discovery_port}, "
              f"{'lockstep' if args.lockstep else f'speedup {args.speedup:g}'})", flush=True)
        done.wait()
        s = server.stats
        print(f"serve-imc: stopped at sim t={server.time:.0f} s; received {s.received}, sent {s.sent}, "
              f"malformed {s.malformed}, unknown {s.unknown}, dropped {s.dropped}", flush=True)
    return 0


def dune_config(args: argparse.Namespace) -> int:
    from pipeinspect.config.loader import ConfigError
    from pipeinspect.imc.dune_config import write_dune_config

    if not args.spacing > 0:
        raise ConfigError(f"--spacing: expected a positive number of metres, got {args.spacing}")
    if not args.margin >= 0:
        raise ConfigError(f"--margin: expected metres >= 0, got {args.margin}")
    scenario = load_scenario(args.scenario)
    out = Path(args.out)
    cfg = write_dune_config(scenario, out, base_dir=Path(args.scenario).resolve().parent, spacing=args.spacing,
                            margin=args.margin)
    n0, n1, e0, e1 = cfg.extent
    print(f"dune-config: {cfg.config} and {cfg.bathymetry} ({cfg.points} points, north {n0:.0f}..{n1:.0f} m, "
          f"east {e0:.0f}..{e1:.0f} m)")
    print("  cp -r", f"{out}/.", "<dune>/user/etc/")
    print("  rm -rf <dune-build>/db/lauv-simulator-1/Cache   # the cached origin overrides Initial Position")
    print(f"  ./dune -c {cfg.name} -p Simulation")
    return 0
