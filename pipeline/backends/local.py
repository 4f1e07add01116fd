"""Local backend: worker processes started once (spawn, one numeric thread each) that receive parts one at a time.

A fresh interpreter per worker, with the thread variables set before numpy or torch load, rather than a fork of the
driver: a fork would inherit the driver's thread pools and locks. At most `jobs` calls are in flight, so when a
worker dies the calls it may have been running are known; they are retried on a fresh pool, one at a time, so that a
death is charged only to the call whose worker died (a call is lost after `attempts` deaths of its own).
"""
from __future__ import annotations

import multiprocessing
import os
import sys
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterator, Sequence

from . import ONE_THREAD_ENV, Backend, Lost


def _start_worker(env: dict[str, str]) -> None:
    """Runs first in each worker, before a part's inputs are unpickled (and numpy and torch with them)."""
    os.environ.update(env)
    torch = sys.modules.get("torch")  # already loaded by the parent's main module: limit it now
    if torch is not None:
        torch.set_num_threads(1)


def run_calls(backend: Backend, fn: Callable, calls: Sequence[tuple]) -> Iterator[tuple[int, object]]:
    """fn(*calls[i]) -> (i, result or Lost) as each finishes; in this process when jobs is 1 or one call."""
    if backend.jobs == 1 or len(calls) <= 1:
        for i, args in enumerate(calls):
            yield i, fn(*args)
        return
    deaths = [0] * len(calls)
    todo = list(range(len(calls)))
    alone: set[int] = set()  # in flight when a worker died: rerun with nothing beside them

    def room(running: dict) -> bool:
        solo = todo[0] in alone or any(j in alone for j in running.values())
        return len(running) < (1 if solo else backend.jobs)

    while todo:
        pool = ProcessPoolExecutor(max_workers=min(backend.jobs, len(todo)),
                                   mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_start_worker, initargs=(ONE_THREAD_ENV,))
        running: dict[Future, int] = {}
        broken: list[int] = []
        clean = False  # every call in flight came back: wait for the workers to exit
        try:
            while todo or running:
                while todo and not broken and room(running):
                    i = todo.pop(0)
                    running[pool.submit(fn, *calls[i])] = i
                if not running:
                    break
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = running.pop(fut)
                    try:
                        result = fut.result()
                    except BrokenProcessPool:  # a worker died: every call in flight went with the pool
                        broken.append(i)
                        continue
                    except Exception as err:  # fn itself must not raise; report rather than stop the batch
                        result = Lost(f"the worker failed: {type(err).__name__}: {err}")
                    yield i, result
            clean = not broken
        finally:  # a broken pool, or the driver stopping early (an error, Ctrl-C): do not wait on the workers
            pool.shutdown(wait=clean, cancel_futures=True)
        for i in broken:
            if len(broken) > 1:  # which of them died is not known: each runs alone next
                alone.add(i)
            else:
                deaths[i] += 1
                if deaths[i] >= backend.attempts:
                    yield i, Lost(f"its worker process died on all {deaths[i]} attempts (killed, or out of memory?)")
                    continue
            todo.append(i)
