"""Throw hostile input at every entry point and count what happens.

    nice .venv/bin/python scripts/hostile_input.py [--scenarios 520] [--specs 90] [--datagrams 6000]

Sections (each prints its counts):

* scenario files: mutations of ``scenarios/default.yaml`` (the issue's list of nonsense, text-
  level damage, random leaves replaced by hostile values) flown by ``pipeinspect run`` in a
  forked child each, with a wall-clock limit;
* CLI flags: the bad flags of ``run``, ``serve-imc``, ``campaign`` and ``recover``;
* campaign specs: mutations of ``campaigns/default.yaml`` loaded, their base validated and runs
  drawn (the driver's part), plus a few accepted ones flown as real campaigns;
* IMC: ``serve-imc`` and ``run --backend imc`` in their own processes; well-formed bad
  messages (PlanControl STARTs the server must refuse, spoofed states and Announces) and
  thousands of random datagrams at both, then the link cut by SIGSTOP and by SIGKILL.

A "clean error" is exit 2 with an ``error:`` line and no traceback; a "traceback" is any
traceback or ``internal error`` line; a "hang" is a case killed at its wall-clock limit;
"accepted nonsense" is a case from the issue's list that was not refused.
"""

from __future__ import annotations

import argparse
import copy
import io
import json
import math
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
PY = sys.executable
DEFAULT_TEXT = (ROOT / "scenarios" / "default.yaml").read_text()
DEFAULT: dict[str, Any] = yaml.safe_load(DEFAULT_TEXT)
NAN, INF = float("nan"), float("inf")


# -- running one case in a forked child ---------------------------------------------------------

def in_child(fn: Callable[[], int], limit: float,
             verdict: Callable[[int | None, str], str] | None = None) -> tuple[str, int | None, str]:
    """Run ``fn`` in a forked child with ``limit`` wall seconds; (verdict, exit code, stderr).

    ``verdict`` names the outcome from (exit code, stderr); :func:`judge` by default.
    """
    err = tempfile.TemporaryFile()
    pid = os.fork()
    if pid == 0:  # the child: stderr to the file, stdout discarded
        code = 1
        try:
            os.dup2(err.fileno(), 2)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            sys.stderr = os.fdopen(2, "w", buffering=1)
            with redirect_stdout(io.StringIO()):
                code = fn()
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
        except BaseException:  # noqa: BLE001 - a traceback is what the harness counts
            import traceback

            traceback.print_exc()
            code = 1
        finally:
            sys.stderr.flush()
            os._exit(int(code))
    deadline = time.monotonic() + limit
    status = None
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.02)
    else:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        err.seek(0)
        return "hang", None, err.read().decode(errors="replace")
    err.seek(0)
    text = err.read().decode(errors="replace")
    code = os.waitstatus_to_exitcode(status) if status is not None else None
    return (verdict or judge)(code, text), code, text


def judge(code: int | None, stderr: str) -> str:
    if "Traceback" in stderr or "internal error" in stderr or (code is not None and code < 0):
        return "traceback"
    if code == 0:
        return "valid run"
    if code == 2 and "error:" in stderr:
        return "clean error"
    return f"exit {code}"


def cli(argv: list[str]) -> Callable[[], int]:
    def run() -> int:
        from pipeinspect.cli import main

        return main(argv)
    return run


# -- scenario mutations -------------------------------------------------------------------------

def with_(path: str, value: Any, base: dict[str, Any] | None = None) -> dict[str, Any]:
    data = copy.deepcopy(base or DEFAULT)
    node: Any = data
    keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
    for k in keys[:-1]:
        node = node[k] if isinstance(k, int) else node.setdefault(k, {})
    node[keys[-1]] = value
    return data


# The list: every one of these must be refused.
NONSENSE: list[tuple[str, Any]] = [
    ("pipelines.0.points", [[NAN, 0.0], [10.0, 0.0]]), ("pipelines.0.points", [[INF, 0.0], [10.0, 0.0]]),
    ("pipelines.0.points", [[1e300, 0.0], [10.0, 0.0]]), ("restricted_zones.0.polygon.0", [NAN, 1100.0]),
    ("survey_area.width", INF), ("survey_area.width", 1e12), ("mission.survey_hstep", INF),
    ("time_step", 1e-6), ("pipelines.0.points_latlon", [[95.0, 0.0], [41.0, -8.0]]),
    ("seabed.depth", True), ("seabed.depth", "yes"), ("seabed.slope_north", NAN), ("seabed.slope_east", INF),
    ("survey_area.north", NAN), ("survey_area.length", INF), ("current.north", NAN), ("current.east", INF),
    ("vehicle.start", [NAN, 0.0]), ("vehicle.start_heading", INF),
    ("restricted_zones.0.polygon.1", [INF, 1100.0]),
    ("faults", [{"kind": "battery_drop", "time": NAN, "level": 5.0}]),
    ("faults", [{"kind": "sonar_dropout", "time": 10.0, "end": INF}]),
    ("seabed.depth", INF), ("pipelines.0.diameter", INF), ("vehicle.battery.capacity_wh", INF),
    ("pipelines", []), ("pipelines.0.points", [[250.0, -175.0], [250.0, -175.0]]),
    ("pipelines.0.points", [[5000.0, 5000.0], [5100.0, 5000.0]]), ("survey_area.east", 20000.0),
    ("survey_area.length", 1e-6), ("survey_area.width", 1e-6),
    ("pipelines.0.buried", [{"start": 700.0, "end": 900.0}]),
    ("pipelines.0.buried", [{"start": 100.0, "end": 200.0}, {"start": 150.0, "end": 250.0}]),
    ("pipelines.0.buried", [{"start": 2000.0, "end": 2100.0}]),
    ("restricted_zones.0.polygon", [[0.0, 1100.0], [100.0, 1100.0], [200.0, 1100.0]]),
    ("restricted_zones.0.polygon", [[0.0, 1100.0], [100.0, 1100.0], [100.0, 1100.0], [0.0, 1200.0]]),
    ("restricted_zones.0.polygon", [[0.0, 1100.0], [100.0, 1200.0], [100.0, 1100.0], [0.0, 1200.0]]),
    ("restricted_zones.0.polygon", [[-100.0, -100.0], [100.0, -100.0], [100.0, 100.0], [-100.0, 100.0]]),
    ("vehicle.start", [1e6, 0.0]), ("vehicle.start_depth", 200.0),
    ("vehicle.cruise_speed", 2.0), ("vehicle.battery.low_percent", 100.0),
    ("vehicle.battery", {"initial_percent": 10.0, "low_percent": 15.0}), ("origin.lat", 90.0),
    ("pipelines.0.name", "x" * 5_000_000), ("origin.lat", -90.0), ("mission.tick_rate_hz", 1e-6),
]


def text_mutants(rng: random.Random) -> list[tuple[str, bytes]]:
    """File-level damage: encodings, binary, truncation, duplicate keys, nesting, aliases, huge ints."""
    t = DEFAULT_TEXT
    out: list[tuple[str, bytes]] = [
        ("utf-16", t.encode("utf-16")), ("latin-1 byte", t.replace("Leix", "Lei\udcf5x").encode(errors="surrogateescape")),
        ("binary", bytes(rng.randrange(256) for _ in range(4096))), ("empty", b""),
        ("duplicate key", (t + "\nname: again\n").encode()), ("duplicate nested", (t + "\nvehicle: {}\n").encode()),
        ("deep nesting", ("x: " + "[" * 20000 + "]" * 20000).encode()),
        ("alias bomb", ("a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
            f"{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]\n"
            for p, c in zip("abcdefgh", "bcdefghi", strict=True))).encode()),
        ("huge int", (t + "\nx: " + "9" * 5000 + "\n").encode()),
        ("NUL", t.replace("name", "na\x00me", 1).encode()), ("a list", b"- 1\n- 2\n"), ("scalar", b"42\n"),
        ("tabs", t.replace("  ", "\t", 3).encode()), ("python tag", (t + "\nx: !!python/object:os.system [ls]\n").encode()),
    ]
    for i in range(46):
        cut = rng.randrange(1, len(t))
        out.append((f"truncated {i}", t[:cut].encode()))
    return out


HOSTILE_VALUES: list[Any] = [NAN, INF, -INF, 1e300, -1e300, -1.0, 0.0, 1e-6, 1e12, True, False, None, "yes", "no",
                             "", "x" * 1000, [], {}, [0.0], [[0.0, 0.0]], 10**40, -5, 3, 0.5, 2.5, 100.0]


def _get(data: Any, path: str) -> Any:
    node = data
    for k in path.split("."):
        node = node[int(k)] if k.isdigit() else node[k]
    return node


def leaves(node: Any, prefix: str = "") -> list[str]:
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in leaves(v, f"{prefix}{k}.")]
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in leaves(v, f"{prefix}{i}.")] or [prefix[:-1]]
    return [prefix[:-1]]


EXTRA_FIELDS = ["vehicle.max_speed", "vehicle.start_depth", "vehicle.battery.initial_percent", "time_step",
                "mission.tick_rate_hz", "mission.max_mission_time", "sensors.camera.rate_hz", "perception.miss_rate",
                "seabed.kind", "survey_area.bearing", "mission.local_search_hstep", "mission.goto_radius"]


def scenario_section(n: int, tmp: Path, rng: random.Random, limit: float) -> Counter[str]:
    cases: list[tuple[str, bytes, bool]] = []
    for path, value in NONSENSE:
        cases.append((f"nonsense {path}={str(value)[:30]}", yaml.safe_dump(with_(path, value)).encode(), True))
    # A truncated file may still be a valid scenario (defaults fill what was cut): either outcome is fine.
    cases += [(name, data, not name.startswith("truncated")) for name, data in text_mutants(rng)]
    paths = leaves(DEFAULT) + EXTRA_FIELDS
    while len(cases) < n:
        k = rng.choice([1, 1, 2])
        data = copy.deepcopy(DEFAULT)
        desc = []
        plausible = rng.random() < 0.4  # a realistic edit: a number scaled by 0.5-1.5
        for _ in range(k):
            path, value = rng.choice(paths), rng.choice(HOSTILE_VALUES + [rng.uniform(-1e4, 1e4)])
            if plausible:
                try:
                    old = _get(data, path)
                except (KeyError, IndexError, TypeError):
                    old = None
                if isinstance(old, float | int) and not isinstance(old, bool):
                    value = round(old * rng.uniform(0.5, 1.5), 3)
            try:
                data = with_(path, value, data)
            except (KeyError, IndexError, TypeError):
                continue
            desc.append(f"{path}={str(value)[:20]}")
        cases.append(("random " + ",".join(desc), yaml.safe_dump(data).encode(), False))
    counts: Counter[str] = Counter()
    bad: list[str] = []
    for i, (name, data, must_refuse) in enumerate(cases):
        f = tmp / f"mutant{i}.yaml"
        f.write_bytes(data)
        argv = ["run", str(f), "--out", str(tmp / "runs" / str(i)), "--quiet", "--no-images", "--perception",
                "oracle", "--max-time", "40"]
        verdict, code, err = in_child(cli(argv), limit)
        counts[verdict] += 1
        if must_refuse and verdict != "clean error":
            counts["accepted nonsense"] += 1
            bad.append(f"  accepted nonsense: {name}: {verdict}")
        if verdict in ("traceback", "hang") or verdict.startswith("exit"):
            bad.append(f"  {verdict}: {name}: {err.strip().splitlines()[-1][:200] if err.strip() else ''}")
        if "error:" in err and len(err) > 4000:
            counts["long error (> 4000 chars)"] += 1
    counts["total"] = len(cases)
    print(f"scenario files ({len(cases)} mutations of default.yaml, {sum(c[2] for c in cases)} must be refused):")
    for line in bad[:30]:
        print(line)
    return counts


def flags_section(tmp: Path, limit: float) -> Counter[str]:
    scen = str(ROOT / "scenarios" / "default.yaml")
    a_file = tmp / "a-file"
    a_file.write_text("x")
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    busy_port = busy.getsockname()[1]
    notbag = tmp / "not-a-bag"
    notbag.mkdir(exist_ok=True)
    (notbag / "x.txt").write_text("hello")
    cases: list[tuple[str, list[str] | Callable[[], int]]] = [
        ("run --out FILE", ["run", scen, "--out", str(a_file)]),
        ("run --out unwritable", ["run", scen, "--out", "/proc/hostile-out"]),
        ("run --seed -1", ["run", scen, "--seed", "-1", "--out", str(tmp / "o1")]),
        ("run --max-time -5", ["run", scen, "--max-time", "-5", "--out", str(tmp / "o2")]),
        ("run --max-time nan", ["run", scen, "--max-time", "nan", "--out", str(tmp / "o3")]),
        ("run --max-time inf", ["run", scen, "--max-time", "inf", "--out", str(tmp / "o3")]),
        ("run /dev/zero", ["run", "/dev/zero", "--out", str(tmp / "o4")]),
        ("run --imc-port 99999", ["run", scen, "--backend", "imc", "--imc-port", "99999", "--out", str(tmp / "o5")]),
        ("serve-imc --port 99999", ["serve-imc", scen, "--port", "99999"]),
        ("serve-imc port in use", ["serve-imc", scen, "--port", str(busy_port)]),
        ("serve-imc --speedup 0", ["serve-imc", scen, "--speedup", "0"]),
        ("serve-imc --speedup nan", ["serve-imc", scen, "--speedup", "nan"]),
        ("serve-imc --host 0.0.0.0", ["serve-imc", scen, "--host", "0.0.0.0"]),
        ("campaign --seed -1", ["campaign", str(ROOT / "campaigns" / "smoke.yaml"), "--seed", "-1", "--out",
                                str(tmp / "c1")]),
        ("campaign --runs 0", ["campaign", str(ROOT / "campaigns" / "smoke.yaml"), "--runs", "0", "--out",
                               str(tmp / "c2")]),
        ("campaign --out FILE", ["campaign", str(ROOT / "campaigns" / "smoke.yaml"), "--out", str(a_file)]),
        ("recover not-a-bag", lambda: __import__("pipeinspect.record.recover", fromlist=["main"]).main([str(notbag)])),
    ]
    counts: Counter[str] = Counter()
    print(f"CLI flags ({len(cases)} cases):")
    for name, argv in cases:
        verdict, _, err = in_child(cli(argv) if isinstance(argv, list) else argv, limit)
        counts[verdict] += 1
        if verdict != "clean error":
            counts["accepted nonsense"] += 1
            print(f"  {name}: {verdict}: {err.strip()[-200:]}")
    busy.close()
    counts["total"] = len(cases)
    return counts


def run_without_server(tmp: Path) -> Counter[str]:
    """``run --backend imc`` with nothing listening: a clean error after the connect timeout."""
    t0 = time.monotonic()
    done = subprocess.run([PY, "-m", "pipeinspect", "run", str(ROOT / "scenarios" / "default.yaml"), "--backend",
                           "imc", "--imc-port", str(free_port()), "--out", str(tmp / "noserver"), "--quiet"],
                          cwd=ROOT, capture_output=True, text=True, timeout=200)
    verdict = judge(done.returncode, done.stderr)
    print(f"run --backend imc, no server: {verdict} after {time.monotonic() - t0:.0f} s: "
          f"{done.stderr.strip()[-160:]}")
    return Counter({verdict: 1, "total": 1})


# -- campaign specs -----------------------------------------------------------------------------

def spec_section(n: int, tmp: Path, rng: random.Random, limit: float, flown: int) -> Counter[str]:
    spec_text = (ROOT / "campaigns" / "default.yaml").read_text()
    spec: dict[str, Any] = yaml.safe_load(spec_text)
    spec["base"] = str(ROOT / "scenarios" / "default.yaml")
    fixed: list[tuple[str, Any, bool]] = [
        ("base", "/dev/null", True), ("base", "/dev/zero", True), ("geometry.length", [300.0, INF], True),
        ("geometry.weights", {"straight": INF}, True), ("faults.sonar_dropout.count", [1, 100_000_000], True),
        ("buried.count", [0, 1_000_000_000], True), ("faults.battery_drop.level", [150.0, 200.0], True),
        ("faults.sonar_dropout.duration", [-10.0, -1.0], True), ("geometry.diameter", [-1.0, 0.0], True),
        ("perception_errors.miss_rate", [2.0, 3.0], True), ("current.speed", [NAN, 0.1], True),
        ("run_timeout_s", INF, True), ("seed", -1, True), ("runs", 10**12, True), ("runs", True, True),
        ("geometry.length", [NAN, NAN], True),
    ]
    cases: list[tuple[str, bytes, bool]] = [(f"{p}={str(v)[:30]}", yaml.safe_dump(with_(p, v, spec)).encode(), m)
                                            for p, v, m in fixed]
    cases += [("non-UTF-8", spec_text.replace("name", "n\udce9me", 1).encode(errors="surrogateescape"), True),
              ("duplicate key", (yaml.safe_dump(spec) + "runs: 3\n").encode(), True)]
    paths = [p for p in leaves(spec) if not p.startswith("overrides")] + [
        "faults.sonar_dropout.count", "buried.count", "faults.battery_drop.level", "geometry.diameter"]
    values: list[Any] = [NAN, INF, -1.0, 0.0, 1e9, True, None, "yes", [], [1.0, 0.5], [0.0, 1e6], [1, 10**8],
                         [NAN, 1.0], [-5.0, 5.0], [0.1, 0.2], 0.5, 3, {"straight": 0.0}]
    while len(cases) < n:
        path, value = rng.choice(paths), rng.choice(values)
        try:
            data = with_(path, value, spec)
        except (KeyError, IndexError, TypeError):
            continue
        cases.append((f"random {path}={str(value)[:20]}", yaml.safe_dump(data).encode(), False))
    counts: Counter[str] = Counter()
    accepted: list[Path] = []
    print(f"campaign specs ({len(cases)} mutations of campaigns/default.yaml):")
    for i, (name, data, must_refuse) in enumerate(cases):
        f = tmp / f"spec{i}.yaml"
        f.write_bytes(data)

        def draw(f: Path = f) -> int:
            from pipeinspect.campaign.runner import CampaignOptions, load_base
            from pipeinspect.campaign.sampling import draw_run
            from pipeinspect.campaign.spec import load_spec
            from pipeinspect.config import ConfigError, scenario_from_dict

            try:
                s = load_spec(f)
                base = load_base(s, f)
                CampaignOptions(spec=f, out=tmp)
                for index in range(3):
                    try:
                        scenario_from_dict(draw_run(s, base, index).scenario, "drawn")
                    except ConfigError:
                        pass  # that run's failure, recorded by the campaign
            except ConfigError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
            return 0

        verdict, _, err = in_child(draw, limit)
        counts[verdict] += 1
        if must_refuse and verdict != "clean error":
            counts["accepted nonsense"] += 1
            print(f"  accepted nonsense: {name}: {verdict}")
        if verdict in ("traceback", "hang"):
            print(f"  {verdict}: {name}: {err.strip()[-200:]}")
        if verdict == "valid run":
            accepted.append(f)
    counts["total"] = len(cases)
    # A few accepted specs flown as real (tiny) campaigns: every run must come back as a row.
    for f in accepted[:flown]:
        data = yaml.safe_load(f.read_text())
        data.update({"max_time": 60.0, "run_timeout_s": 60.0})
        f.write_text(yaml.safe_dump(data))
        done = subprocess.run([PY, "-m", "pipeinspect", "campaign", str(f), "--runs", "2", "--workers", "1",
                               "--out", str(tmp / f"camp-{f.stem}"), "--quiet"], cwd=ROOT, capture_output=True,
                              text=True, timeout=600)
        verdict = "campaign flown" if done.returncode in (0, 1) and "Traceback" not in done.stderr else "traceback"
        counts[verdict] += 1
        print(f"  flown {f.name}: exit {done.returncode}: {done.stdout.strip().splitlines()[0][:120] if done.stdout.strip() else done.stderr[-200:]}")
    return counts


# -- IMC ----------------------------------------------------------------------------------------

def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def udp_ports_of(pid: int) -> list[int]:
    """The loopback UDP ports a process has bound (from /proc: no cooperation needed)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        m = re.match(r"socket:\[(\d+)\]", target)
        if m:
            inodes.add(m.group(1))
    ports = []
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        parts = line.split()
        if parts[9] in inodes:
            ports.append(int(parts[1].split(":")[1], 16))
    return ports


class Imc:
    """serve-imc + run --backend imc, each in its own process."""

    def __init__(self, tmp: Path, name: str, speedup: float = 20.0) -> None:
        import imcpy  # noqa: F401 - fail early when imcpy is missing

        self.discovery = [free_port(), free_port()]
        scen = ROOT / "scenarios" / "default.yaml"
        self.server = subprocess.Popen(
            [PY, "-m", "pipeinspect", "serve-imc", str(scen), "--port", "0", "--speedup", str(speedup),
             "--announce-ports", ",".join(map(str, self.discovery)), "--announce-period", "0.5"],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert self.server.stdout is not None
        line = self.server.stdout.readline()
        m = re.search(r"on 127\.0\.0\.1:(\d+)", line)
        if not m:
            raise RuntimeError(f"serve-imc did not start: {line}")
        self.port = int(m.group(1))
        self.out = tmp / name
        self.client = subprocess.Popen(
            [PY, "-m", "pipeinspect", "run", str(scen), "--backend", "imc", "--imc-port", str(self.port),
             "--out", str(self.out), "--quiet", "--no-images", "--perception", "oracle"],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        traj = self.out / "trajectory.csv"
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and not (traj.exists() and traj.stat().st_size > 2000):
            if self.client.poll() is not None:
                raise RuntimeError(f"client ended early: {self.client.communicate()[1][-400:]}")
            time.sleep(0.2)
        self.client_port = next(p for p in udp_ports_of(self.client.pid))

    def alive(self) -> bool:
        return self.server.poll() is None and self.client.poll() is None

    def trajectory_rows(self) -> int:
        return sum(1 for _ in (self.out / "trajectory.csv").open())

    def close(self) -> None:
        for p in (self.client, self.server):
            if p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
                os.kill(p.pid, signal.SIGKILL)
                p.wait()


def bad_messages(server_id: int) -> list[tuple[str, Any]]:
    """Well-formed messages that must not be acted upon (STARTs the server must refuse, spoofs)."""
    import imcpy

    def rows(**kw: float) -> Any:
        m = imcpy.Rows()
        f = {"lat": 0.7188, "lon": -0.1519, "bearing": 0.0, "width": 100.0, "length": 100.0, "hstep": 10.0,
             "z": 5.0, "speed": 1.5, "alternation": 100, "coff": 0, **kw}
        for k, v in f.items():
            setattr(m, k, v)
        m.z_units, m.speed_units, m.flags = imcpy.ZUnits.DEPTH, imcpy.SpeedUnits.METERS_PS, 2
        return m

    def point(cls: Any, **kw: float) -> Any:
        m = cls()
        f = {"lat": 0.7188, "lon": -0.1519, "z": 5.0, "speed": 1.5, **kw}
        for k, v in f.items():
            setattr(m, k, v)
        m.z_units, m.speed_units = imcpy.ZUnits.DEPTH, imcpy.SpeedUnits.METERS_PS
        return m

    out: list[tuple[str, Any]] = []
    for k, v in [("hstep", NAN), ("width", NAN), ("hstep", 1e-3), ("width", 1e5), ("length", INF),
                 ("bearing", NAN), ("bearing", INF), ("width", INF), ("hstep", INF), ("hstep", -1.0),
                 ("length", 1e9), ("lat", NAN), ("lon", INF), ("lat", 100.0), ("z", NAN), ("speed", NAN),
                 ("speed", -5.0), ("speed", 0.0), ("speed", 1e9), ("z", -50.0), ("z", 1e6), ("cross_angle", NAN)]:
        out.append((f"Rows {k}={v}", rows(**{k: v})))
    for k, v in [("speed", -5.0), ("speed", 0.0), ("speed", 1e9), ("z", -50.0), ("z", 1e6), ("lat", 100.0),
                 ("lon", NAN), ("z", INF)]:
        out.append((f"Goto {k}={v}", point(imcpy.Goto, **{k: v})))
    for cls in (imcpy.StationKeeping, imcpy.PopUp):
        for k, v in [("radius", NAN), ("radius", INF), ("speed", NAN)]:
            m = point(cls, **{k: v}) if k == "speed" else point(cls)
            if k == "radius":
                m.radius = v
            out.append((f"{cls.__name__} {k}={v}", m))
    fr = imcpy.FollowReference()
    fr.timeout, fr.control_src, fr.control_ent = NAN, 0xFFFF, 0xFF
    out.append(("FollowReference timeout=nan", fr))
    two = imcpy.PlanSpecification()
    out.append(("PlanSpecification without maneuvers", two))
    out.append(("Goto z_units NONE", point(imcpy.Goto)))
    out[-1][1].z_units = imcpy.ZUnits.NONE
    return out


def imc_section(tmp: Path, rng: random.Random, n_datagrams: int) -> Counter[str]:
    import imcpy

    from pipeinspect.imc.node import crc16

    counts: Counter[str] = Counter()
    pair = Imc(tmp, "imc-fuzz")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    me = 0x4777
    server_id = 0x3E01

    def send(msg: Any, port: int, src: int = me, stamp: float | None = None) -> None:
        msg.src, msg.dst = src, 0xFFFF
        msg.timestamp = time.time() if stamp is None else stamp
        sock.sendto(imcpy.Packet.serialize(msg), ("127.0.0.1", port))

    def drain(seconds: float) -> list[Any]:
        got, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                got.append(imcpy.Packet.deserialize(sock.recv(65536)))
            except (TimeoutError, RuntimeError, ValueError):
                continue
        return got

    try:
        ann = imcpy.Announce()
        ann.sys_name, ann.sys_type, ann.owner = "hostile", imcpy.SystemType.CCU, 0xFFFF
        ann.services = f"imc+udp://127.0.0.1:{sock.getsockname()[1]}/"
        send(ann, pair.port)
        drain(1.0)
        bad = bad_messages(server_id)
        refused = accepted = 0
        for i, (name, arg) in enumerate(bad):
            pc = imcpy.PlanControl()
            pc.type, pc.op, pc.request_id, pc.plan_id, pc.flags = (pc.TypeEnum.REQUEST, pc.OperationEnum.START,
                                                                   9000 + i, f"hostile-{i}", 0)
            pc.arg = arg
            send(pc, pair.port)
            replies = [m for m in drain(0.6) if isinstance(m, imcpy.PlanControl) and m.request_id == 9000 + i
                       and m.type != pc.TypeEnum.REQUEST]
            if any(r.type == pc.TypeEnum.SUCCESS for r in replies):
                accepted += 1
                print(f"  accepted by the server: {name}")
            elif replies:
                refused += 1
            else:
                counts["no reply"] += 1
                print(f"  no reply to: {name}")
        # Spoofs aimed at the client: the vehicle's id from another port, NaN stamps, a new Announce.
        es = imcpy.EstimatedState()
        es.lat, es.lon, es.x = math.radians(41.185), math.radians(-8.7062), 9999.0
        spoofs = 0
        for stamp in (NAN, INF, -1.0, time.time()):
            send(es, pair.client_port, src=server_id, stamp=stamp)
            spoofs += 1
        imp = imcpy.Announce()
        imp.sys_name, imp.services = "impostor", f"imc+udp://127.0.0.1:{pair.port}/"
        send(imp, pair.client_port, src=0x3E77)
        spoofs += 1
        for _ in range(3000):  # Announces with random ids: the server's table must stay bounded
            send(ann, pair.port, src=rng.randrange(0x5000, 0xF000))
        spoofs += 1
        n_bad = len(bad) + spoofs
        print(f"IMC well-formed bad messages: {n_bad} ({len(bad)} STARTs: {refused} refused, {accepted} accepted; "
              f"{spoofs} spoofs / floods at the client and server)")
        counts["bad messages"] = n_bad
        counts["accepted nonsense"] += accepted
        # Random datagrams at both.
        es.x = 0.0
        templates = []
        for msg in (es, imcpy.SimulatedState(), imcpy.Heartbeat(), ann, imcpy.Abort(), imcpy.PlanControlState()):
            msg.src, msg.dst = server_id, 0xFFFF
            msg.timestamp = time.time()
            templates.append(imcpy.Packet.serialize(msg))
        for _, arg in bad[:10]:
            pc = imcpy.PlanControl()
            pc.type, pc.op, pc.arg, pc.src, pc.dst = pc.TypeEnum.REQUEST, pc.OperationEnum.START, arg, me, 0xFFFF
            templates.append(imcpy.Packet.serialize(pc))
        rows0 = pair.trajectory_rows()
        for i in range(n_datagrams):
            base = bytearray(rng.choice(templates))
            mode = rng.randrange(4)
            if mode == 0:
                data = rng.randbytes(rng.randrange(0, 400))
            elif mode == 1:
                data = bytes(base[: rng.randrange(len(base))])
            else:
                for _ in range(rng.randrange(1, 8)):
                    base[rng.randrange(len(base))] = rng.randrange(256)
                if mode == 3:  # keep the CRC valid so the mutant decodes
                    struct.pack_into("<H", base, len(base) - 2, crc16(bytes(base[:-2])))
                data = bytes(base)
            sock.sendto(data, ("127.0.0.1", pair.port if i % 2 else pair.client_port))
            if i % 500 == 0:
                time.sleep(0.05)
        time.sleep(3.0)
        grew = pair.trajectory_rows() > rows0
        alive = pair.alive() and grew
        print(f"IMC datagrams: {n_datagrams} random datagrams sent (half to serve-imc, half to the client): "
              f"server {'alive' if pair.server.poll() is None else 'DEAD'}, client "
              f"{'alive and flying' if alive else 'NOT FLYING'}")
        counts["datagrams"] = n_datagrams
        counts["survived" if alive else "died"] += 1
    finally:
        sock.close()
        pair.close()
    for how in ("SIGSTOP", "SIGKILL"):
        pair = Imc(tmp, f"imc-{how.lower()}")
        try:
            t0 = time.monotonic()
            os.kill(pair.server.pid, getattr(signal, how))
            try:
                _, err = pair.client.communicate(timeout=120)
                code: int | None = pair.client.returncode
            except subprocess.TimeoutExpired:
                code, err = None, ""
            wall = time.monotonic() - t0
            metrics = json.loads((pair.out / "metrics.json").read_text()) if (pair.out / "metrics.json").exists() else {}
            complete = all((pair.out / n).exists() for n in ("metrics.json", "trajectory.csv", "config.yaml",
                                                             "tree_log.jsonl"))
            ok = code not in (0, None) and metrics.get("outcome") == "link_lost" and complete and "Traceback" not in err
            counts["link loss handled" if ok else "link loss NOT handled"] += 1
            print(f"link loss by {how}: client exit {code} after {wall:.1f} s, outcome {metrics.get('outcome')!r}, "
                  f"error {str(metrics.get('error'))[:80]!r}, run folder {'complete' if complete else 'INCOMPLETE'}")
        finally:
            pair.close()
    return counts


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenarios", type=int, default=520)
    ap.add_argument("--specs", type=int, default=90)
    ap.add_argument("--datagrams", type=int, default=6000)
    ap.add_argument("--flown-campaigns", type=int, default=3)
    ap.add_argument("--limit", type=float, default=120.0, help="wall seconds per case before it counts as a hang")
    ap.add_argument("--seed", type=int, default=20)
    ap.add_argument("--skip", default="", help="comma list of sections to skip: scenarios,flags,specs,imc")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import pipeinspect.cli
    import pipeinspect.config.consistency  # noqa: F401 - loaded once, before the forks
    import pipeinspect.sensors.camera  # noqa: F401
    import pipeinspect.world.texture  # noqa: F401

    pipeinspect.cli.build_parser()  # imports every sub-command's module
    import pipeinspect.mission.run  # noqa: F401
    import pipeinspect.report.plots  # noqa: F401

    rng = random.Random(args.seed)
    skip = set(filter(None, args.skip.split(",")))
    results: dict[str, Counter[str]] = {}
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="hostile-") as d:
        tmp = Path(d)
        if "flags" not in skip:
            results["CLI flags"] = flags_section(tmp, args.limit)
            results["run, no server"] = run_without_server(tmp)
        if "specs" not in skip:
            results["campaign specs"] = spec_section(args.specs, tmp, rng, args.limit, args.flown_campaigns)
        if "imc" not in skip:
            results["IMC"] = imc_section(tmp, rng, args.datagrams)
        if "scenarios" not in skip:
            with redirect_stderr(sys.stderr):
                results["scenario files"] = scenario_section(args.scenarios, tmp, rng, args.limit)
    print(f"\nsummary ({time.monotonic() - t0:.0f} s):")
    worst = 0
    for name, c in results.items():
        print(f"  {name}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
        worst += c["traceback"] + c["hang"] + c["accepted nonsense"] + c["died"] + c["link loss NOT handled"]
    return 1 if worst else 0


if __name__ == "__main__":
    sys.exit(main())
