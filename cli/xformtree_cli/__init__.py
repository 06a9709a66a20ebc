"""The ``xformtree`` / ``xft`` command line (click). Thin: parse flags, call the library, print."""

import os
import sys

# One BLAS thread: the CLI's linear algebra is on tiny (3x3, 4x4) matrices, and OpenBLAS
# spawning a thread pool per core makes `import numpy` (so every start-up) slower and
# noisier on shared machines (measured on 2 cores, two runs of 40 cold `import numpy`:
# median 128/107 -> 88/93 ms, stdev 39/27 -> 26/19 ms).
# Must run before numpy is imported; a value the user set wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _exit_interrupted(signum: int, frame: object) -> None:
    try:
        os.write(2, b"xformtree: interrupted\n")
    except OSError:
        pass
    os._exit(130)


# Running as the console script: a Ctrl-C from here on (the imports of the entry module
# and of click, numpy…) ends the process at once with status 130 and one line, before any
# output exists. entry.main installs the same handler for other launchers; errors.run
# replaces it while the command runs.
if sys.argv and os.path.basename(sys.argv[0]) in ("xft", "xformtree"):
    import signal

    signal.signal(signal.SIGINT, _exit_interrupted)
