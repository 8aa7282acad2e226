"""Where runs execute: a local process pool (default, no set-up) or a Ray cluster.

Both call the same :func:`execute_run` on the same tasks, so results depend only on the seeds.
An engine keeps a bounded number of tasks in flight (tasks are drawn lazily, and an interrupt
loses at most those) and hands each row to ``on_row`` in the driver as it arrives.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from pipeinspect.campaign.worker import RunTask, build_row, die_with_parent, execute_run

OnRow = Callable[[dict[str, Any]], None]
MAX_ATTEMPTS = 2  # a task whose worker process dies twice is recorded as crashed
RAY_CLUSTER_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"  # Ray's multi-node switch (see _loopback_node)


class Engine(Protocol):
    workers: int

    def run(self, tasks: Iterator[RunTask], on_row: OnRow) -> None: ...


def crashed_row(task: RunTask, why: str, tb: str | None = None) -> dict[str, Any]:
    """The row of a run whose worker died (no result came back from it)."""
    return build_row(task, Path(task.run_dir), "error", why, tb, None, 0.0)


@dataclass
class LocalEngine:
    """``ProcessPoolExecutor`` over forkserver processes (fork is unsafe with threads in the driver)."""

    workers: int = 2

    def _pool(self) -> ProcessPoolExecutor:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["pipeinspect.campaign.worker", "pipeinspect.mission.run"])
        # Workers end with the driver (die_with_parent): a SIGKILLed campaign leaves no process behind.
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=die_with_parent,
                                   initargs=(os.getpid(),))

    def run(self, tasks: Iterator[RunTask], on_row: OnRow) -> None:
        window = 2 * self.workers
        retry: list[tuple[RunTask, int]] = []
        pool = self._pool()
        inflight: dict[Future[dict[str, Any]], tuple[RunTask, int]] = {}
        try:
            while True:
                while len(inflight) < window:
                    if retry:
                        task, attempt = retry.pop()
                    else:
                        nxt = next(tasks, None)
                        if nxt is None:
                            break
                        task, attempt = nxt, 1
                    inflight[pool.submit(execute_run, task)] = (task, attempt)
                if not inflight:
                    return
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                broken = False
                for fut in done:
                    task, attempt = inflight.pop(fut)
                    try:
                        row = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        if attempt >= MAX_ATTEMPTS:
                            on_row(crashed_row(task, "worker process died", traceback.format_exc()))
                        else:
                            retry.append((task, attempt + 1))
                        continue
                    except Exception as err:  # noqa: BLE001 - e.g. a result that does not unpickle
                        row = crashed_row(task, f"{type(err).__name__}: {err}", traceback.format_exc())
                    on_row(row)
                if broken:  # every task still in the dead pool is retried in a fresh one
                    retry.extend((t, a + 1) for t, a in inflight.values())
                    inflight.clear()
                    pool.shutdown(wait=False, cancel_futures=True)
                    pool = self._pool()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def _loopback_node(ray_constants: Any) -> Iterator[None]:
    """While a local Ray node starts: its single-machine mode, whose node address is loopback.

    On Linux Ray replaces a 127.0.0.1 node address by the host's external one (``ray.init``'s
    ``_node_ip_address`` goes through ``resolve_ip_for_localhost``), and its GCS, raylet and
    workers then bind every interface. ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` is the switch of
    the mode Ray uses on Windows and macOS: the node address is loopback and every server binds
    it. Ray reads the variable once at import (into ``ray_constants.ENABLE_RAY_CLUSTER``), hence
    both are set; child processes inherit the variable. Both are restored after start-up.
    """
    old_env = os.environ.get(RAY_CLUSTER_ENV)
    old_flag = ray_constants.ENABLE_RAY_CLUSTER
    os.environ[RAY_CLUSTER_ENV] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = old_flag
        if old_env is None:
            os.environ.pop(RAY_CLUSTER_ENV, None)
        else:
            os.environ[RAY_CLUSTER_ENV] = old_env


def exposed_listeners() -> list[str]:
    """This process tree's sockets bound beyond loopback (none known where /proc cannot tell)."""
    from pipeinspect.campaign.listening import listeners

    return [str(x) for x in listeners() or [] if not x.loopback]


@dataclass
class RayEngine:
    """Ray tasks: ``address`` joins a cluster ("auto" = the one on this node); none starts a local
    one bound to loopback (``allow_remote``: Ray's own default binding, every interface)."""

    workers: int = 2
    address: str | None = None
    allow_remote: bool = False

    def _start_local(self, ray: Any) -> None:
        kwargs: dict[str, Any] = {"num_cpus": self.workers, "include_dashboard": False, "log_to_driver": False}
        if self.allow_remote:
            ray.init(**kwargs)
            print("warning: --engine ray --allow-remote: the local Ray node listens on every interface "
                  "(any system that reaches it can run code here)", file=sys.stderr)
            return
        from ray._private import ray_constants

        with _loopback_node(ray_constants):
            ray.init(**kwargs)
        exposed = exposed_listeners()
        if exposed:  # a Ray that ignores the switch: refuse rather than serve the network
            ray.shutdown()
            from pipeinspect.config.loader import ConfigError

            raise ConfigError(f"--engine ray: the local Ray node listens beyond loopback ({'; '.join(exposed[:4])}); "
                              "this Ray cannot be confined to 127.0.0.1: use --engine local, or add --allow-remote "
                              "to accept it")

    def run(self, tasks: Iterator[RunTask], on_row: OnRow) -> None:
        try:
            import ray
        except ModuleNotFoundError as err:
            from pipeinspect.config.loader import ConfigError

            raise ConfigError("--engine ray needs Ray: pip install 'pipeinspect[ray]'") from err
        started = False
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, log_to_driver=False)
            else:
                self._start_local(ray)
                started = True
        try:
            capacity = max(1, int(ray.cluster_resources().get("CPU", self.workers)))
            remote = ray.remote(num_cpus=1, max_retries=MAX_ATTEMPTS - 1)(execute_run)
            inflight: dict[Any, RunTask] = {}
            exhausted = False
            while True:
                while not exhausted and len(inflight) < 2 * capacity:
                    task = next(tasks, None)
                    if task is None:
                        exhausted = True
                        break
                    inflight[remote.remote(task)] = task
                if not inflight:
                    return
                done, _ = ray.wait(list(inflight), num_returns=1)
                for ref in done:
                    task = inflight.pop(ref)
                    try:
                        on_row(ray.get(ref))
                    except ray.exceptions.RayError as err:
                        on_row(crashed_row(task, f"ray task failed: {type(err).__name__}", str(err)))
        finally:
            if started:
                ray.shutdown()


def make_engine(name: str, workers: int, address: str | None, allow_remote: bool = False) -> Engine:
    if name == "ray":
        return RayEngine(workers, address, allow_remote)
    if address:
        from pipeinspect.config.loader import ConfigError

        raise ConfigError("--address is for --engine ray")
    return LocalEngine(workers)
