"""The worker side's own exceptions, in one place."""


class CliError(Exception):
    """A bad argument or input to a command: printed as one line, exit status 2."""
