"""Work buffers shared by every planner of a thread.

A planning cycle fills about a megabyte of arrays. Fresh arrays of that size
cost page faults every cycle, so they are reused; and one set per planner costs
cache misses where many AUVs plan in one process: 50 planners' sets are tens of
megabytes, more than the caches hold, so every cycle started by reading its own
cold buffers back from memory. One set per thread, shared by all its planners,
stays in cache: 50 AUVs in one process used about 3 % less CPU (8 interleaved
pairs of 30 s runs).

What a buffer holds is valid until the next cycle of any planner of the thread:
the planner reads what it needs (the chosen path) before it returns.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from typing import TypeVar

import numpy as np
from numpy.typing import DTypeLike, NDArray

T = TypeVar("T")
_local = threading.local()


def shared(key: Hashable, make: Callable[[], T]) -> T:
    """This thread's one object for `key`, made by `make()` the first time it is asked for."""
    try:
        pool: dict[Hashable, object] = _local.pool
    except AttributeError:
        pool = _local.pool = {}
    obj = pool.get(key)
    if obj is None:
        obj = pool[key] = make()
    return obj  # type: ignore[return-value]


def leading(name: str, shape: tuple[int, ...], axis: int, dtype: DTypeLike) -> NDArray:
    """An empty array of `shape`, a view of the first shape[axis] entries along `axis`
    of this thread's buffer `name`, which grows (to the largest size asked for so far,
    doubled) but is never kept in more than one size."""
    holder = shared(("leading", name, shape[:axis], shape[axis + 1 :], dtype), _Holder)
    buf = holder.array
    if buf is None or buf.shape[axis] < shape[axis]:
        size = list(shape)
        size[axis] = max(shape[axis], 2 * (0 if buf is None else buf.shape[axis]))
        buf = holder.array = np.empty(size, dtype)
    return buf[(slice(None),) * axis + (slice(0, shape[axis]),)]


class _Holder:
    """A slot for one growing buffer."""

    def __init__(self) -> None:
        self.array: NDArray | None = None
