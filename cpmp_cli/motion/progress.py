"""The progress line ``cpmp explore`` shows on a terminal (and nowhere else).

One line per mode's tree, redrawn in place (carriage return) while the tree
grows, then left standing when it stops:

    explore  ━━━━━━━━━━━━━━╸━━━━━━━━━  mode 2 door1_open (1 queued)  1574/3000 states  3 label sets  0.4 s  saturated

It is drawn with rich's progress bar but not inside a rich ``Live`` display:
the tree grows inside OMPL's C++ loop, in a spawned child process that exits
without running exit handlers, so nothing here may need stopping (Live hides
the cursor until stopped). Callers check ``settings.progress`` and that stderr
is a terminal.
"""

from __future__ import annotations

import time

_state = {"mode": "", "number": 0, "queued": 0, "started": 0.0, "console": None}


def _console():
    if _state["console"] is None:
        from rich.console import Console

        _state["console"] = Console(stderr=True, highlight=False)
    return _state["console"]


def mode_started(name: str, queued: int) -> None:
    """A new mode's tree starts growing; ``queued`` modes wait after it."""
    _state.update(mode=name, number=_state["number"] + 1, queued=queued, started=time.perf_counter())


def tree_grew(states: int, budget: int, label_sets: int, stopped: str = "") -> None:
    """Redraw the line: ``states`` of ``budget`` grown, ``label_sets`` distinct label sets seen in this mode,
    and once the tree stops, why (``stopped``)."""
    from rich.progress_bar import ProgressBar
    from rich.table import Table

    console = _console()
    line = Table.grid(padding=(0, 2))
    line.add_column(no_wrap=True)
    line.add_column(no_wrap=True)
    line.add_column(no_wrap=True, overflow="ellipsis")
    queued = f" ({_state['queued']} queued)" if _state["queued"] else ""
    seconds = time.perf_counter() - _state["started"] if _state["started"] else 0.0
    line.add_row(
        "explore",
        ProgressBar(total=max(budget, 1), completed=min(states, budget), width=24),
        f"mode {_state['number']} {_state['mode']}{queued}  {states}/{budget} states  {label_sets} label sets  {seconds:.1f} s"
        + (f"  {stopped}" if stopped else ""),
    )
    with console.capture() as captured:
        console.print(line, width=max(console.width - 1, 40))
    console.file.write(captured.get().rstrip("\n") + "\r")
    console.file.flush()


def tree_done() -> None:
    """Leave the mode's last line standing."""
    console = _console()
    console.file.write("\n")
    console.file.flush()
