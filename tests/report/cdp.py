"""Headless Chromium driven over the DevTools protocol (a loopback WebSocket), as a person's browser.

Opens a page, collects every console error, uncaught exception and browser log error (a blocked
network request, a CSP violation), evaluates DOM checks and saves a screenshot.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import websockets

CHROMIUM = next((c for c in ("chromium", "chromium-browser", "google-chrome") if shutil.which(c)), None)


@dataclass
class PageResult:
    errors: list[str] = field(default_factory=list)
    values: dict[str, Any] = field(default_factory=dict)


async def _session(ws_url: str, url: str, checks: dict[str, str], screenshot: Path | None,
                   width: int, height: int) -> PageResult:
    res = PageResult()
    async with websockets.connect(ws_url, max_size=1 << 28) as ws:
        ids = iter(range(1, 1 << 30))
        pending: dict[int, asyncio.Future[Any]] = {}
        loaded = asyncio.Event()

        async def reader() -> None:
            async for raw in ws:
                msg = json.loads(raw)
                if "id" in msg and msg["id"] in pending:
                    pending.pop(msg["id"]).set_result(msg)
                    continue
                method, p = msg.get("method"), msg.get("params", {})
                if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                    res.errors.append("console: " + " ".join(str(a.get("value", a.get("description")))
                                                             for a in p.get("args", [])))
                elif method == "Runtime.exceptionThrown":
                    d = p.get("exceptionDetails", {})
                    res.errors.append("exception: " + str(d.get("exception", {}).get("description", d.get("text"))))
                elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                    res.errors.append("log: " + p["entry"].get("text", ""))
                elif method == "Page.loadEventFired":
                    loaded.set()

        task = asyncio.create_task(reader())

        async def call(method: str, **params: Any) -> Any:
            i = next(ids)
            fut: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
            pending[i] = fut
            await ws.send(json.dumps({"id": i, "method": method, "params": params}))
            reply = await asyncio.wait_for(fut, 60)
            if "error" in reply:
                raise RuntimeError(f"{method}: {reply['error']}")
            return reply.get("result", {})

        for domain in ("Runtime", "Log", "Page"):
            await call(f"{domain}.enable")
        await call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False)
        await call("Page.navigate", url=url)
        await asyncio.wait_for(loaded.wait(), 60)
        await asyncio.sleep(0.3)  # let late errors arrive
        if screenshot is not None:  # as the page opens, before the checks click and zoom
            shot = await call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
            screenshot.parent.mkdir(parents=True, exist_ok=True)
            screenshot.write_bytes(base64.b64decode(shot["data"]))
        for name, expr in checks.items():
            r = await call("Runtime.evaluate", expression=expr, returnByValue=True)
            if "exceptionDetails" in r:
                res.errors.append(f"check {name}: {r['exceptionDetails'].get('text')}")
            res.values[name] = r.get("result", {}).get("value")
        task.cancel()
    return res


def open_page(path: Path, checks: dict[str, str], screenshot: Path | None = None, width: int = 1400,
              height: int = 1800) -> PageResult:
    """Load ``path`` in headless Chromium; return console/exception/log errors and the checks' values."""
    assert CHROMIUM is not None, "chromium is not installed (make system installs it)"
    # Chromium's helper processes may still write to the profile as it is removed: a busy
    # machine made the removal fail ('Directory not empty'), which is not what a test checks.
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--hide-scrollbars",
             "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0", f"--user-data-dir={profile}",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
            env={**os.environ, "TMPDIR": profile})  # its singleton socket dir goes with the profile, not into /tmp
        try:
            assert proc.stderr is not None
            browser_url = None
            for line in proc.stderr:
                m = re.search(r"DevTools listening on (ws://\S+)", line)
                if m:
                    browser_url = m.group(1)
                    break
            assert browser_url is not None, "chromium did not start its DevTools endpoint"
            port = browser_url.split(":")[2].split("/")[0]
            import urllib.request

            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
                target = next(t for t in json.load(r) if t.get("type") == "page")
            return asyncio.run(_session(target["webSocketDebuggerUrl"], path.resolve().as_uri(), checks, screenshot,
                                        width, height))
        finally:
            os.killpg(proc.pid, signal.SIGTERM)  # the browser and its helpers
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
