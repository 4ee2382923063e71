"""Worker entry points for drawing figures in other processes.

A process that only hands jobs on (``rmp reproduce``'s main process) never imports matplotlib:
the jobs travel pickled. This module imports nothing heavy itself, so that a spawned worker
that unpickles a call to it starts in milliseconds and leaves the drawing modules to
:func:`imported_idly`.
"""

from __future__ import annotations

import os
import pickle
import sys
import threading


def listed(folder: tuple) -> list[tuple[bool, bytes]]:
    """A folder's FigureJobs, subtitled, with the studies' figures (``folder`` is (path,
    subtitle, studies)), each pickled, after whether it draws a single figure; each paper
    figure twice, its error panels linear and (``{stem}_log``) on the log scale where the
    paper's claim, the errors' tails, can be read."""
    from rmp.output.plots import figure_jobs

    path, subtitle, studies = folder
    return [
        (job.stem is not None, pickle.dumps(job))
        for job in figure_jobs(path, log_errors=True, subtitle=subtitle, studies=studies)
    ]


def drawn(job) -> None:
    """Draw a pickled FigureJob of :func:`listed` or the animation (folder, experiment); (None)
    only import, so that a worker is ready when the figures are (:func:`imported_idly`)."""
    if job is None:
        imported_idly()
        return
    from rmp.output.animate import animate
    from rmp.output.plots import draw

    if isinstance(job, bytes):
        draw(pickle.loads(job))
    else:
        animate(*job)


def imported_idly() -> None:
    """Import the drawing modules in a thread of the lowest priority (on Linux a thread has its
    own nice value), so that a drawer started while its command flies takes only an idle
    core; the worker itself keeps its priority and draws at it. numpy is imported first, by
    the caller, so that any thread it starts (a BLAS pool) keeps the caller's priority."""
    import numpy  # noqa: F401 - see above

    def imports() -> None:
        try:
            if sys.platform.startswith("linux"):  # elsewhere a thread's id is not what setpriority takes
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
            import rmp.output.animate  # noqa: F401 - imported for the drawings to come
            import rmp.output.plots  # noqa: F401
        except Exception:  # noqa: BLE001 - the drawing that imports them again reports it
            pass

    thread = threading.Thread(target=imports, name="rmp-imports")
    thread.start()
    thread.join()
