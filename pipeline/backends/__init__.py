"""Where a batch's parts are computed: `local` worker processes on this machine, or the tasks of a Ray cluster.

Both run calls fn(*args) of a module-level function with picklable arguments (run.compute_part and a part's inputs)
and yield (index, result) as each call finishes, in completion order. fn reports a part's own failure in its result;
a worker that dies mid-call (killed, out of memory) is retried on a fresh worker, and a call whose worker died on
every attempt comes back as a `Lost` result: a part is never silently dropped. Workers never write files: the
driver alone writes the part folders and the manifest.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

KINDS = ("local", "ray")

# Each worker computes one part at a time on one core: the numeric libraries get one thread each, set before they
# are imported, so that N workers on N cores do not run N x cores threads.
ONE_THREAD_ENV = {name: "1" for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                         "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "TBB_NUM_THREADS")}


class BackendError(RuntimeError):
    """The backend cannot be used (not installed, cluster unreachable); the message says what to do."""


@dataclass(frozen=True)
class Backend:
    """kind:     "local" (worker processes on this machine) or "ray".
    jobs:     local worker processes; 1 computes in the driver's own process.
    address:  Ray cluster to join ("auto", "HOST:6379", "ray://HOST:10001"); None starts a local Ray instance.
    cpus:     CPUs of a local Ray instance; None: this machine's cores.
    attempts: tries per part when its worker dies (the first one included)."""

    kind: str = "local"
    jobs: int = 1
    address: str | None = None
    cpus: int | None = None
    attempts: int = 3

    def __post_init__(self):
        if self.kind not in KINDS:
            raise BackendError(f"unknown backend {self.kind!r} (use one of {', '.join(KINDS)})")
        if self.jobs < 1 or self.attempts < 1 or (self.cpus is not None and self.cpus < 1):
            raise BackendError("jobs, cpus and attempts must be at least 1")
        if self.address is not None and self.kind != "ray":
            raise BackendError("an address is for the ray backend (--backend ray --address ADDR)")

    def describe(self) -> str:
        if self.kind == "ray":
            return f"ray cluster at {self.address}" if self.address else \
                f"local ray ({self.cpus or os.cpu_count()} CPUs)"
        return "this process" if self.jobs == 1 else f"{self.jobs} local worker processes"


@dataclass(frozen=True)
class Lost:
    """A call whose worker died on every attempt; message says how often and why, as far as is known."""

    message: str


def run_calls(backend: Backend, fn: Callable, calls: Sequence[tuple]) -> Iterator[tuple[int, object]]:
    """fn(*calls[i]) for every i on the backend -> (i, result or Lost), as each finishes."""
    if backend.kind == "ray":
        from .ray import run_calls as run
    else:
        from .local import run_calls as run
    return run(backend, fn, calls)
