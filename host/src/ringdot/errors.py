"""Exceptions shared by the whole package.

Every error a user can cause (bad file, bad field, bad argument, unreachable device) is a
:class:`RingdotError`; the CLI turns it into one line on stderr and exit status 2.
"""


class RingdotError(ValueError):
    """A problem with the input or the environment, described in one line for the user."""


class FormatError(RingdotError):
    """A malformed file: the message names the file, the line or field, and what was expected."""

    def __init__(self, source: str, where: str | int | None, expected: str) -> None:
        loc = f"{source}:{where}" if where is not None else str(source)
        super().__init__(f"{loc}: {expected}")
        self.source = source
        self.where = where


class DeviceError(RingdotError):
    """A beacon, port or external tool did not behave (timeout, exception reply, missing port)."""
