"""The ``cpmp`` console script and ``python -m cpmp_cli``: the command line, started cheaply.

``main`` gives SIGINT and SIGTERM their default effect before anything else is
imported (typer and the options take a tenth of a second), so that a Ctrl-C or
a ``kill`` during start-up ends the process at once and silently, as for any
command, instead of printing a KeyboardInterrupt traceback; a stage then sets
its own handlers (``cli._signals_end_the_stage``). Importing this module does
nothing: programs that import cpmp_cli keep their handlers.
"""

import signal


def main() -> None:
    """Entry point of the ``cpmp`` console script (pyproject.toml's ``[project.scripts]``)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from cpmp_cli.cli import main as run_command_line

    run_command_line()


if __name__ == "__main__":
    main()
