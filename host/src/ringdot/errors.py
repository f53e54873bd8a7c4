"""Exceptions shared by the whole package.

Every error a user can cause is a :class:`RingdotError`; the CLI turns it into one line on stderr
and exit status 2. The kinds say whose fault it is:

* :class:`FormatError` — a file that does not follow its contract (names the file and line);
* :class:`ConfigError` — a bad option value, argument or destination (names the option);
* :class:`DeviceError` — a beacon, port or external tool that did not behave;
* :class:`DeviceTimeout` — a device that did not answer in time.

``RingdotError`` derives from :class:`Exception`, not :class:`ValueError`, so a programming error
that raises ``ValueError`` is never mistaken for a user's mistake.
"""


class RingdotError(Exception):
    """A problem with the input or the environment, described in one line for the user."""


class FormatError(RingdotError):
    """A malformed file: the message names the file, the line or field, and what was expected."""

    def __init__(self, source: str, where: str | int | None, expected: str) -> None:
        loc = f"{source}:{where}" if where is not None else str(source)
        super().__init__(f"{loc}: {expected}")
        self.source = source
        self.where = where


class ConfigError(RingdotError):
    """A bad option or argument value, or an output destination that cannot be written."""


class DeviceError(RingdotError):
    """A beacon, port or external tool did not behave (exception reply, missing port)."""


class DeviceTimeout(DeviceError):
    """A device did not answer within its timeout."""
