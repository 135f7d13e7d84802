"""cpmp: Combining Planning and Motion Planning (Choi & Amir) as a command-line toolchain."""

import os as _os
import signal as _signal
import sys as _sys

__version__ = "0.1.0"

# The ``cpmp`` console script: a Ctrl-C while it is still importing (half a second) ends it silently, as
# for any command, instead of Python's KeyboardInterrupt traceback; a stage sets its own handlers
# (cli._signals_end_the_stage). Programs importing cpmp_cli keep theirs.
if _os.path.basename(getattr(_sys, "argv", [""])[0] or "") == "cpmp":
    try:
        _signal.signal(_signal.SIGINT, _signal.SIG_DFL)
    except ValueError:  # imported outside the main thread: nothing to protect
        pass
