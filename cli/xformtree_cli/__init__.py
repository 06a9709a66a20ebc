"""The ``xformtree`` / ``xft`` command line (click). Thin: parse flags, call the library, print."""

# Running as the console script, this is the first code of ours that runs: Ctrl-C from
# here on (the imports of the entry module and of click, numpy…) ends the process at once
# with status 130 and one line, before any output exists. Only the C module `_signal` is
# imported first (`signal` would load enum) and `os`/`sys`, which Python's own start-up has
# loaded already. entry.main installs the same handler for other launchers; errors.run
# replaces it while the command runs. Before this line Python itself is starting (site,
# .pth files, the launcher's import of this package): nothing of ours can answer a
# Ctrl-C there.
import _signal
import os
import sys


def _exit_interrupted(signum: int, frame: object) -> None:
    try:
        os.write(2, b"xformtree: interrupted\n")
    except OSError:
        pass
    os._exit(130)


if sys.argv and os.path.basename(sys.argv[0]) in ("xft", "xformtree"):
    _signal.signal(_signal.SIGINT, _exit_interrupted)

# One BLAS thread: the CLI's linear algebra is on tiny (3x3, 4x4) matrices, and OpenBLAS
# spawning a thread pool per core makes `import numpy` (so every start-up) slower and
# noisier on shared machines (measured on 2 cores, two runs of 40 cold `import numpy`:
# median 128/107 -> 88/93 ms, stdev 39/27 -> 26/19 ms).
# Must run before numpy is imported; a value the user set wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
