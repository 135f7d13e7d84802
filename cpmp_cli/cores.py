"""How many processes are worth running side by side on this machine (``explore --workers``)."""

from __future__ import annotations

import os

# --workers above this many per usable core only oversubscribes the machine (64 workers on 2 cores
# did not finish a 500-state run in a minute); the artifacts do not depend on the count, so a larger
# value is refused rather than silently lowered.
WORKERS_PER_CORE = 4


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one, else os.cpu_count())."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def max_workers() -> int:
    """The largest ``--workers`` explore accepts."""
    return WORKERS_PER_CORE * usable_cores()
