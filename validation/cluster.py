"""The Dask cluster that ``zrp survey`` spreads chains over and ``zrp validate`` spreads state
chunks over: an embedded ``LocalCluster`` of single-threaded worker processes, or an existing
cluster reached through its scheduler's address.

Workers are processes, not threads: the engines' Python adapters hold the GIL between library
calls, and one process per core is what makes a run use every core. A worker of an existing
cluster must be able to import zrp and the engines' libraries, and read the model files.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

#: seconds to reach an existing scheduler, and then for it to have a worker, before giving up
CONNECT_TIMEOUT_S = 10
WORKER_TIMEOUT_S = 10


def cores() -> int:
    """Cores this process may run on: the default number of worker processes."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def local_cluster(workers: int):
    """An embedded ``LocalCluster`` of ``workers`` single-threaded processes, its dashboard on
    any free port (two runs at once do not collide) and its logs silenced below errors."""
    from distributed import LocalCluster

    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        dashboard_address=":0", silence_logs=logging.ERROR)


def connect(scheduler: str):
    """A ``Client`` of the existing cluster at ``scheduler``, once it has a worker.

    Raises:
        ValueError: the address is not one, the scheduler cannot be reached or has no worker
            in time (:data:`CONNECT_TIMEOUT_S`, :data:`WORKER_TIMEOUT_S`; one line, naming
            the address).
    """
    from distributed import Client

    with quiet_logs():
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, ValueError, TypeError) as exc:
            raise ValueError(f"cannot connect to the Dask scheduler {scheduler!r}: "
                             f"{' '.join(str(exc).split())}") from None
        try:
            client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
        except (OSError, TimeoutError):
            client.close()
            raise ValueError(f"the Dask scheduler {scheduler!r} has no worker (waited "
                             f"{WORKER_TIMEOUT_S} s)") from None
    return client


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator:
    """A ``Client`` for the duration of the block: of the cluster at ``scheduler``
    (:func:`connect`), else of an embedded :func:`local_cluster` of ``workers`` processes
    (default: one per core), closed afterwards."""
    from distributed import Client

    with quiet_logs():
        if scheduler is not None:
            client = connect(scheduler)
            try:
                yield client
            finally:
                client.close()
            return
        with local_cluster(workers or cores()) as cluster, Client(cluster) as client:
            yield client


@contextlib.contextmanager
def quiet_logs() -> Iterator[None]:
    """Dask's own log messages below errors left out while the cluster runs: ``silence_logs``
    quiets only the handlers of Dask's logger, and a library that configures the root logger
    (``logging.basicConfig``) would print the scheduler's comings and goings in the run's
    output."""
    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def worker_count(client) -> int:
    """Workers of the client's cluster now."""
    return len(client.scheduler_info()["workers"])
