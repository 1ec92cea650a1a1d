"""Errors raised for bad input and failed solves."""

from __future__ import annotations

import errno


class DesignError(ValueError):
    """A design, run or campaign input is out of its allowed range.

    The message always names the field (dotted path), the value given and
    what is allowed, e.g. ``catenary.contact_wire.tension = -5.0: must be > 0 N``.
    """

    def __init__(self, field: str, value, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")


class SolveError(RuntimeError):
    """A static solve did not converge (the message says where it stopped)."""


class OutputError(RuntimeError):
    """A result could not be written (the message names the file, the cause and what was kept)."""


def describe_os_error(e: OSError) -> str:
    """The cause of a failed write in words."""
    words = {
        errno.ENOSPC: "no space left on the device",
        errno.EDQUOT: "the disk quota is exceeded",
        errno.EACCES: "permission denied",
        errno.EPERM: "operation not permitted",
        errno.EROFS: "the file system is read-only",
        errno.ENOENT: "the directory does not exist",
    }
    return words.get(e.errno, e.strerror or str(e))


def remedy(e: OSError) -> str:
    """What to do about a failed write."""
    return {
        errno.ENOSPC: "free some space",
        errno.EDQUOT: "free some of the quota",
        errno.EROFS: "make the file system writable",
        errno.EACCES: "fix the permission",
        errno.EPERM: "fix the permission",
    }.get(e.errno, "fix the cause")
