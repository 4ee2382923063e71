"""The one error type for user mistakes; the CLI turns it into one line and exit code 2."""


class UserError(ValueError):
    """A bad config value, override, argument or input file, described in one line."""
