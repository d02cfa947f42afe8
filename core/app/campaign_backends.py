"""Where a campaign's series run: spawned local processes, or Ray tasks on a cluster.

Each backend takes the self-contained :class:`~icedock.app.campaign.SeriesTask` list and yields
each series' result as it finishes, in any order.  The driver stores every result as it
arrives, and the reports read only the database, so the backends can differ only in where the
work happens, never in the report.

Every series gets a fresh process with one BLAS and one llvmpipe thread (GL is not fork-safe,
and a K-worker campaign should use K cores): ``spawn`` and ``max_tasks_per_child=1`` locally,
``max_calls=1`` and the same environment variables under Ray.
"""

from __future__ import annotations

import importlib.util
import logging
import multiprocessing
import os
import signal
import socket
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Callable, Iterator

from icedock.app import campaign
from icedock.app.campaign import SeriesTask


class BackendError(Exception):
    """The backend cannot run the campaign (Ray missing, no cluster at the address)."""


def check(backend: str, address: str | None = None) -> None:
    """Refuse, before anything is written, a backend this installation cannot run, and a Ray
    address nothing listens at (``ray.init`` would retry it for ever, warning every few
    seconds)."""
    if backend == "ray" and importlib.util.find_spec("ray") is None:
        raise BackendError("--backend ray needs Ray, an optional extra: pip install 'icedock[ray]'")
    if address == "auto" and backend == "ray":
        address = _running_cluster()
    if address is None or address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=5.0).close()
    except ValueError:
        raise BackendError(f"--address {address}: expected host:port (or auto)") from None
    except OSError as exc:
        raise BackendError(
            f"no Ray cluster at {address}: nothing answers there ({exc.strerror or exc})"
        ) from None


def _running_cluster() -> str | None:
    """The address ``--address auto`` finds (RAY_ADDRESS, else the cluster ``ray start`` left
    in Ray's temp folder), or BackendError when there is none: ray.init would say so only after
    the campaign's files were written.  None where this Ray resolves it otherwise."""
    try:
        from ray._private.services import get_ray_address_from_environment
    except ImportError:  # Ray's own lookup moved: ray.init will tell
        return None
    try:
        return str(get_ray_address_from_environment("auto", None))
    except ConnectionError as exc:
        raise BackendError(f"--address auto: no Ray cluster running here ({exc})") from None


@contextmanager
def _environment(values: dict[str, str]):
    """``os.environ`` with ``values`` while workers are spawned (they inherit it), then as
    it was."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _ignore_interrupts() -> None:
    """A worker leaves Ctrl-C to the campaign, which stops the pool (ignored, it is not caught
    by ``Run._catch_interrupts`` either, which takes over only a handler).  Idle, a worker had
    died with a traceback; flying, it had ended its run interrupted."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class WorkerLost(BackendError):
    """A worker process died while flying a series (the OOM killer, a kill)."""


def local(tasks: list[SeriesTask], workers: int) -> Iterator[dict]:
    """The series in ``workers`` spawned processes on this machine, a fresh one per series.
    The workers' environment holds while the pool runs: it spawns a new worker per series.  A
    worker that dies is :class:`WorkerLost` (multiprocessing's Pool waited for its series for
    ever; the executor notices)."""
    ctx = multiprocessing.get_context("spawn")
    with _environment(campaign.worker_environment()):
        pool = ProcessPoolExecutor(
            min(workers, len(tasks)),
            mp_context=ctx,
            initializer=_ignore_interrupts,
            max_tasks_per_child=1,
        )
        try:
            for done in as_completed([pool.submit(campaign.run_series, t) for t in tasks]):
                yield done.result()
        except BrokenProcessPool:
            raise WorkerLost(
                "a worker process died while flying a series (killed, or out of memory?); the"
                " finished series are stored: run again to resume"
            ) from None
        except BaseException:
            # stop the series in flight: the executor has no terminate (Python 3.14 adds one)
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def connected(
    backend: str, workers: int, address: str | None
) -> Iterator[Callable[[list[SeriesTask]], Iterator[dict]]]:
    """The backend, ready: ``run(tasks)`` yields the series' results.  Ray's cluster is joined
    (or a local one started) here, before the campaign writes anything, so a cluster that
    refuses this driver (no auth token, another Ray) is BackendError with nothing written;
    Ray's session ends with the block."""
    check(backend, address)
    if backend == "local":
        yield lambda tasks: local(tasks, workers)
        return
    ray_lib = _join_ray(workers, address)
    try:
        yield lambda tasks: _ray_series(ray_lib, tasks)
    finally:
        ray_lib.shutdown()


def _join_ray(workers: int, address: str | None):
    """Ray, joined to the cluster at ``address``, whose CPUs decide how many series run at
    once, or else to a local cluster of ``workers`` CPUs started for this campaign."""
    import ray as ray_lib  # an optional extra: check() has made sure it is there

    try:
        ray_lib.init(
            # "local" starts one, as documented: None joins the cluster `ray start` last
            # recorded in /tmp/ray (ray_current_cluster), and refused num_cpus there
            address=address or "local",
            num_cpus=None if address else workers,
            runtime_env={"env_vars": campaign.worker_environment()},
            include_dashboard=False,
            log_to_driver=False,
            logging_level=logging.WARNING,
        )
    except (ConnectionError, ValueError, RuntimeError) as exc:
        where = f"at {address}" if address else f"of {workers} CPUs started here"
        raise BackendError(f"no Ray cluster {where}: {exc}") from None
    return ray_lib


def _ray_series(ray_lib, tasks: list[SeriesTask]) -> Iterator[dict]:
    """The series as Ray tasks.  The cluster's nodes must have this icedock installed (the
    driver checks each result's code version)."""
    remote = ray_lib.remote(num_cpus=1, max_calls=1)(campaign.run_series)
    pending = [remote.remote(t) for t in tasks]
    try:
        while pending:
            ready, pending = ray_lib.wait(pending, num_returns=1)
            yield ray_lib.get(ready[0])
    except BaseException:
        for ref in pending:
            ray_lib.cancel(ref, force=True)
        raise
