"""Python's cyclic garbage collector held off while a stage builds large acyclic structures.

Reading a 19000-action domain, partitioning it and running Algorithm 4 allocate
millions of small tuples, lists and records that never form reference cycles:
reference counting frees every one of them. Yet each allocation burst triggers
the cyclic collector, and its oldest generation rescans the whole growing heap:
measured on the rooms-chain N=1024 task (bench/scaling_bench.py), 43% of the
factored planner's CPU time (8.9 s -> 5.1 s with the collector off, the same
peak memory). ``paused()`` switches it off for such a block; after it the
collector runs as before and frees whatever cycles the block made.
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from typing import Iterator


@contextmanager
def paused() -> Iterator[None]:
    """No cyclic collection inside the block (nested blocks, or a collector already off, stay as they are)."""
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
