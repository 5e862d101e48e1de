"""Errors a user can cause and is meant to read.

Every error raised at the edges (files, command line, HTTP) is an
:class:`InputError` whose message is one line naming the circle, field or value
that is wrong and why. The command line prints it and exits with status 2.
"""


class QuadwalkError(Exception):
    """Base class of every error quadwalk raises on purpose."""


class InputError(QuadwalkError, ValueError):
    """Invalid user input: a file, a field, a value. The message is for people."""


class WorkLimitError(InputError):
    """A request that would take more work (time, memory, disk) than the documented limit.

    The message names the limit and the value; the HTTP API answers it 422.
    """


class CancelledError(QuadwalkError):
    """Work stopped on purpose before it finished (the server is stopping, say)."""
