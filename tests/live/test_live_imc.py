"""The live view with ``--backend imc``: a DUNE-like IMC server (``serve-imc``, 40x) in one process,
``run --backend imc --live`` in another, a Foxglove-protocol client on the live port."""

from __future__ import annotations

import asyncio
import subprocess
import sys

import pytest

from tests.imc.conftest import free_udp_ports
from tests.imc.test_cli import ROOT, start_server, stop_server
from tests.live.test_live import SHORT, _free_port
from tests.live.wsclient import capture


@pytest.mark.slow
@pytest.mark.realtime
def test_live_view_over_imc(tmp_path):
    discovery = free_udp_ports(2)
    proc, imc_port = start_server(SHORT, discovery, 40.0, "--seed", "1")
    port = _free_port()
    run = None
    try:
        run = subprocess.Popen(
            [sys.executable, "-m", "pipeinspect", "run", str(SHORT), "--seed", "1", "--out", str(tmp_path / "imc"),
             "--quiet", "--no-images", "--perception", "oracle", "--max-time", "120", "--backend", "imc",
             "--imc-host", "127.0.0.1", "--imc-port", str(imc_port), "--live", "--live-port", str(port)],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        want = {"/vehicle/fix", "/tf", "/tree/status", "/maneuver", "/scene/mission"}

        async def connect() -> object:
            for _ in range(600):  # the run's server comes up after its imports and the IMC handshake
                if run.poll() is not None:
                    raise AssertionError(f"the run ended before its live view was reached: {run.communicate()[0]}")
                try:
                    return await capture(f"ws://127.0.0.1:{port}", 60.0, want=want)
                except OSError:
                    await asyncio.sleep(0.2)
            raise AssertionError("the live view did not come up")

        cap = asyncio.run(connect())
        out = run.communicate(timeout=120)[0]
        assert run.returncode == 0, out
    finally:
        if run is not None and run.poll() is None:
            run.kill()
        stop_server(proc)
    got = {t for t, v in cap.messages.items() if v}  # type: ignore[attr-defined]
    assert want <= got, want - got
    fix = cap.messages["/vehicle/fix"][-1]  # type: ignore[attr-defined]
    assert abs(fix.latitude - 41.185) < 0.01
