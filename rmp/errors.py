"""The one error type for user mistakes; the CLI turns it into one line and exit code 2."""


class UserError(ValueError):
    """A bad config value, override, argument or input file, described in one line."""


class RunError(RuntimeError):
    """A run that could not finish through no fault of its input (a worker killed, an
    interrupt); one line and exit code 1. What finished is kept."""


def one_line(text: object) -> str:
    """``text`` (an exception's message, say) with its white space folded onto one line."""
    return " ".join(str(text).split())
