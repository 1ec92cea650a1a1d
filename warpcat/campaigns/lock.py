"""One runner per campaign directory: an OS file lock (flock, through the `filelock` package) on
DIR/.lock, which the kernel releases when its holder exits, however it exits (a SIGKILL
included); DIR/lock.json names the holder (host, pid, start time) for whoever finds the
directory held. Readers (`warpcat report DIR`) take no lock."""

from __future__ import annotations

import json
import os
import socket
from datetime import UTC, datetime
from pathlib import Path

from filelock import FileLock, Timeout

from warpcat.errors import DesignError

LOCK = ".lock"
HOLDER = "lock.json"
FILES = (LOCK, HOLDER)
"""The lock's files in a campaign directory (not campaign content)."""


class DirectoryLock:
    """Hold DIR for one `warpcat sweep`; a second one is refused at once, naming the holder."""

    def __init__(self, out: Path, command: str = "warpcat sweep"):
        self.out, self.command = Path(out), command
        self.lock = None
        self.created = False

    def __enter__(self) -> DirectoryLock:
        try:
            self.created = not self.out.exists()
            self.out.mkdir(parents=True, exist_ok=True)
            self.lock = FileLock(str(self.out / LOCK), timeout=0, fallback_to_soft=False)
            self.lock.acquire()
        except Timeout:
            raise DesignError(
                "--out",
                str(self.out),
                f"is held by another {self.command} ({holder(self.out)}): wait for it to finish, or stop it "
                "(Ctrl-C) and run the same command again to resume; `warpcat report DIR` reads it meanwhile",
            ) from None
        except OSError as e:
            raise DesignError("--out", str(self.out), f"cannot be locked ({e.strerror or e})") from None
        info = {
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "started": datetime.now(UTC).isoformat(timespec="seconds"),
            "command": self.command,
        }
        try:
            (self.out / HOLDER).write_text(json.dumps(info))
        except OSError:
            pass  # the lock holds without its note
        return self

    def __exit__(self, *exc) -> None:
        """Release; a directory made for the lock and left holding nothing else goes too."""
        if self.lock is None:
            return
        self.lock.release()
        if self.created and set(os.listdir(self.out)) <= set(FILES):
            for name in FILES:
                (self.out / name).unlink(missing_ok=True)
            self.out.rmdir()


def holder(out: Path) -> str:
    """Who holds DIR, as lock.json says."""
    try:
        h = json.loads((Path(out) / HOLDER).read_text())
        return f"host {h['host']}, pid {h['pid']}, since {h['started']}"
    except (OSError, ValueError, KeyError):
        return "holder unknown"
