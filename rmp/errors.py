"""The one error type for user mistakes; the CLI turns it into one line and exit code 2. And
the record that the process was told to stop, which outlives a KeyboardInterrupt that some
callback swallowed."""

import threading

INTERRUPTED = threading.Event()  # set by the CLI's signal handlers (SIGINT, SIGTERM)


class UserError(ValueError):
    """A bad config value, override, argument or input file, described in one line."""


class RunError(RuntimeError):
    """A run that could not finish through no fault of its input (a worker killed, an
    interrupt); one line and exit code 1. What finished is kept."""


def one_line(text: object) -> str:
    """``text`` (an exception's message, say) with its white space folded onto one line."""
    return " ".join(str(text).split())


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if the process was told to stop, even when the first
    KeyboardInterrupt was swallowed (an exception in a finalizer or callback is 'ignored')."""
    if INTERRUPTED.is_set():
        raise KeyboardInterrupt
