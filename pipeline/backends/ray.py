"""Ray backend: each part is a Ray task on a local Ray instance or on the user's cluster.

Ray reuses a worker process for later tasks, so what a worker loads once (the planner, cached per process in
ocmg.run) serves every part it computes. Ray retries a task whose worker died (max_retries); a task that still
fails is reported as Lost. On a cluster, every node needs ocmg installed and the part files, the --paths folder and
the --model checkpoint at the same paths (a shared file system); results come back to the driver as bytes.
"""
from __future__ import annotations

import logging
import os
from typing import Callable, Iterator, Sequence

from . import ONE_THREAD_ENV, Backend, BackendError, Lost

INSTALL_HINT = "pip install 'ocmg[ray]' (or pip install ray)"


def import_ray():
    try:
        import ray
    except ImportError:
        raise BackendError(f"--backend ray needs Ray, which is not installed: {INSTALL_HINT}") from None
    return ray


def run_calls(backend: Backend, fn: Callable, calls: Sequence[tuple]) -> Iterator[tuple[int, object]]:
    """fn(*calls[i]) as Ray tasks of one CPU each -> (i, result or Lost) as each finishes. Joins a Ray that this
    process already runs; otherwise starts (no address) or connects to one and shuts it down at the end."""
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        where = {"address": backend.address} if backend.address else {"num_cpus": backend.cpus or os.cpu_count()}
        try:
            ray.init(**where, include_dashboard=False, logging_level=logging.WARNING, log_to_driver=False)
        except Exception as err:
            at = f" at {backend.address}" if backend.address else ""
            raise BackendError(f"cannot start or reach Ray{at}: {type(err).__name__}: {err}") from None
    try:
        task = ray.remote(fn).options(num_cpus=1, max_retries=backend.attempts - 1, retry_exceptions=False,
                                      runtime_env={"env_vars": ONE_THREAD_ENV})
        index = {task.remote(*args): i for i, args in enumerate(calls)}
        pending = list(index)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                i = index.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as err:  # the worker or its node died on every attempt
                    first = str(err).strip().splitlines()[0] if str(err).strip() else ""
                    result = Lost(f"its Ray task failed on all {backend.attempts} attempts: "
                                  f"{type(err).__name__}: {first}")
                yield i, result
    finally:
        if started:
            ray.shutdown()
