"""One transform applied to many mesh files: planning, the per-file work, executors.

The transform (:class:`BatchTransform`), column vectors, applied to every vertex::

    M = C · T(translate) · T(p) · R · S · T(-p)        C = U(up_from -> up_to) · K(units)

read right to left: scale about the pivot p, rotate about it, translate, then change units
(K = diag(k, k, k), k = metres per input unit / metres per output unit) and up axis
(U: Y -> Z is +90° about X, Z -> Y is -90° about X). ``translate`` and the pivot are in the
input's units and axes. The pivot is ``origin`` (0, 0, 0), ``center`` (of the file's
axis-aligned bounding box), ``bbox-min`` (its minimum corner) or a point; it depends on the
file, so M is computed per file (and written to the report).

Outputs mirror the inputs' relative folders: a pattern (``assets/**/*.obj``) or a folder
input keeps the path below its fixed leading folder (``assets``); a plain file goes to the
top of the output folder. Every input path gets its output or an entry saying why not
(a path given twice, a FIFO or device, an unknown format). Every output is written
atomically and follows :mod:`xformtree.io.outputs` (never over a file the batch reads,
never through a linked folder below the output folder); the report is an output too.
A result that 32-bit floats cannot hold (inf vertices, geometry collapsed to a point)
fails its file.

The per-file function :func:`process_file` never raises: it returns a :class:`FileResult`
(status ``ok``, ``skipped`` or ``failed`` with the message), so one bad file never stops the
others; :func:`process_files` runs many of them and makes their outputs durable in
groups (one concurrent flush per group, then the renames: a final name only ever holds a
complete, flushed file, and a kill leaves only complete outputs plus hidden temporaries
that the run itself, or the next one, deletes). :func:`run_batch` runs them in this
process (``jobs=1``), in worker processes started once for the run and fed chunks of files
(:mod:`.pool`; a per-file ``timeout`` stops a file that takes too long and replaces its
worker) or on a Dask distributed cluster, whose workers must see the same input and output
paths (a shared file system). Results come back in input order whatever the executor, and
the outputs are the same bytes.

Modules: :mod:`.transform` (the transform), :mod:`.plan` (planning), :mod:`.work` (the
per-file job), :mod:`.pool` (worker processes), :mod:`.executors` (local and Dask),
:mod:`.report` (the report).
"""

from .executors import DASK_INSTALL, run_batch
from .plan import dry_run, plan_batch
from .report import report_document, write_report
from .tasks import BatchPlan, FileResult, FileTask
from .transform import ORDER_TEXT, PIVOTS, UNITS, BatchTransform, meters_per_unit, up_axis_matrix
from .work import process_file, process_files

__all__ = [
    "DASK_INSTALL",
    "ORDER_TEXT",
    "PIVOTS",
    "UNITS",
    "BatchPlan",
    "BatchTransform",
    "FileResult",
    "FileTask",
    "dry_run",
    "meters_per_unit",
    "plan_batch",
    "process_file",
    "process_files",
    "report_document",
    "run_batch",
    "up_axis_matrix",
    "write_report",
]
