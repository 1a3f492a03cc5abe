"""Errors a user can cause, each naming the field, the value and what is allowed.

The command line turns every :class:`WeaverbotsError` into one ``error:`` line on
stderr and exit status 2; from Python they are ordinary exceptions.
"""

from __future__ import annotations


class WeaverbotsError(Exception):
    """Base class of every error caused by a user's input."""


class ParameterError(WeaverbotsError, ValueError):
    """A parameter with a value that is not allowed.

    Parameters
    ----------
    field : str
        The parameter's name, as in MODEL.md section 9.
    value : object
        The offending value, as given.
    allowed : str
        What would have been accepted.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}: {value!r} is not allowed; {allowed}")


class ScenarioError(WeaverbotsError):
    """A scenario that cannot be found or read."""


class RuleError(WeaverbotsError):
    """A decision rule that is unknown or misbehaves."""


class UserCodeError(RuleError):
    """The user's own code (a plugin file, a rule) raised, exited or misbehaved.

    The message names the rule (if any), the file and line, and the exception,
    in one line; the original exception is kept as ``__cause__`` for
    ``weaverbots --debug``.
    """


class Terminated(KeyboardInterrupt):
    """The process was asked to stop (SIGTERM): handled exactly like Ctrl-C.

    Raised by the command line's SIGTERM handler, so that every ``except
    KeyboardInterrupt`` on the way (a sweep keeping its finished points and
    marking its run interrupted) runs as for Ctrl-C.
    """
