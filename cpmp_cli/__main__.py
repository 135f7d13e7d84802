"""The ``cpmp`` console script and ``python -m cpmp_cli``: the command line, started cheaply.

``main`` gives SIGINT and SIGTERM their default effect before anything else is
imported (typer and the options take a tenth of a second), so that a Ctrl-C or
a ``kill`` during start-up ends the process at once and silently, as for any
command, instead of printing a KeyboardInterrupt traceback; a stage then sets
its own handlers (``cli._signals_end_the_stage``). Importing this module does
nothing: programs that import cpmp_cli keep their handlers.

numpy's OpenBLAS runs on one thread (``OPENBLAS_NUM_THREADS=1`` unless the
environment says otherwise, set before numpy is imported): while the main thread
holds SIGINT and SIGTERM blocked (a stage's commit, its handlers being swapped),
the kernel hands a signal to any other thread that does not block it. On an
OpenBLAS thread, CPython's C handler notes the signal but cannot wake the main
thread's interpreter, which then ran to the end and exited 0 with the signal
lost (1-2 in 200 late Ctrl-Cs to ``cpmp extract``; 0 in 500 with one thread).
cpmp's arrays are small: BLAS threads buy it nothing.
"""

import os
import signal

BLAS_THREADS = "1"


def main() -> None:
    """Entry point of the ``cpmp`` console script (pyproject.toml's ``[project.scripts]``)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", BLAS_THREADS)
    from cpmp_cli.cli import main as run_command_line

    run_command_line()


if __name__ == "__main__":
    main()
