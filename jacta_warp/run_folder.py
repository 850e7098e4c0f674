"""The run folder of a jacta-plan or jacta-train run: exclusive lock, overwrite rule, commit marker.

A run folder holds, besides the command's own outputs:

    .lock         flock'ed exclusively by the one process writing the folder (removed when it ends)
    run.json      written when the run's work begins: program, run id, command, start time
    summary.json  written last, with the same run id: the commit marker of a finished run

A folder is *finished* when its ``summary.json`` carries the run id of its ``run.json`` (a folder
written before run ids existed: when it has a summary at all). Every run removes the summary before
it changes anything else, so a folder with a current summary always holds one complete run.

Rules for ``out=``: a new or empty folder is used; a finished or unfinished run folder of the same
command is refused unless ``overwrite=true`` (then nothing of the old run survives) or the run
continues it in place (``resume=`` the same folder); a file, another command's run folder or any
other non-empty folder is always refused. A folder this process created and wrote nothing into is
removed again when the process ends, whether it failed or was interrupted.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import json
import os
import shlex
import shutil
import socket
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from jacta_warp import distributed
from jacta_warp.files import recover_folder, write_json

LOCK = ".lock"
RUN = "run.json"
SUMMARY = "summary.json"

State = Literal["new", "finished", "unfinished", "foreign"]


class RunFolderError(ValueError):
    """A run folder that cannot be used as asked (the command line names it); exit code 2."""


@dataclass(frozen=True)
class RunKind:
    """What a command's run folders look like."""

    program: str
    """``jacta-plan`` or ``jacta-train``."""
    outputs: tuple[str, ...]
    """Entries that mark a folder as this command's run folder even without ``run.json`` (older runs)."""


def _read_json(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def folder_state(path: Path, kind: RunKind) -> State:
    """``new`` (absent, or nothing but a lock file and the ``run.json`` of a run killed before it wrote
    anything), ``finished`` (a current summary), ``unfinished`` (this command's run folder without one)
    or ``foreign`` (anything else)."""
    path = Path(path)
    if not path.exists():
        return "new"
    if not path.is_dir():
        return "foreign"
    names = {entry.name for entry in path.iterdir()} - {LOCK}
    if names <= {RUN}:
        return "new"
    run = _read_json(path / RUN)
    if run is not None and run.get("program") != kind.program:
        return "foreign"
    if run is None and (RUN in names or not names & {SUMMARY, *kind.outputs}):
        return "foreign"
    summary = _read_json(path / SUMMARY)
    if summary is not None and (run is None or summary.get("run_id") == run.get("run_id")):
        return "finished"
    return "unfinished"


def same_folder(a: Path | str, b: Path | str) -> bool:
    return Path(a).resolve() == Path(b).resolve()


def _remove(entry: Path) -> None:
    if entry.is_dir() and not entry.is_symlink():
        shutil.rmtree(entry)
    else:
        entry.unlink(missing_ok=True)


class RunFolder(contextlib.AbstractContextManager):
    """A run folder locked by this process; ``open`` / ``open_source`` create them, ``close`` releases it."""

    def __init__(self, path: Path, kind: RunKind, fd: int | None, created: bool):
        self.path, self.kind = path, kind
        self.run_id: str | None = None
        self._fd: int | None = fd
        self._created = created

    # ------------------------------------------------------------------------- opening
    @staticmethod
    def _lock(path: Path, kind: RunKind, role: str) -> int:
        """Exclusive, non-blocking flock of ``<path>/.lock``; the holder writes who it is into it."""
        lock = path / LOCK
        while True:
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as err:
                raise RunFolderError(f"{role}={path}: cannot write the folder ({err.strerror})") from err
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_json(lock) or {}
                os.close(fd)
                who = f"{holder.get('program', 'another run')} (pid {holder.get('pid', '?')}"
                who += f" on {holder.get('host', '?')})"
                raise RunFolderError(
                    f"{role}={path} is in use by {who}: wait for it to end or choose another folder"
                ) from None
            try:  # the file may have been removed by a holder that ended between our open and flock
                if os.stat(lock).st_ino == os.fstat(fd).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        me = {"program": kind.program, "pid": os.getpid(), "host": socket.gethostname()}
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(me).encode())
        return fd

    @classmethod
    def open(cls, path: Path | str, kind: RunKind, *, overwrite: bool = False, resuming: bool = False) -> RunFolder:
        """Create (if needed) and lock ``out=path`` and apply the rules of the module docstring;
        ``resuming``: the run continues the run in this folder. Leftovers of an interrupted write or
        folder swap are recovered first."""
        path = Path(path)
        if path.exists() and not path.is_dir():
            raise RunFolderError(f"out={path} is a file, not a folder: choose a folder")
        if overwrite and resuming:
            raise RunFolderError(f"out={path}: overwrite=true would discard the run that resume= continues")
        created = not path.exists()
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise RunFolderError(f"out={path}: cannot create the folder ({err.strerror})") from err
        folder = cls(path, kind, cls._lock(path, kind, "out"), created)
        try:
            folder._check(folder_state(path, kind), overwrite, resuming)
            recover_folder(path)  # only in this command's own run folders
        except BaseException:
            folder.close()
            raise
        return folder

    @classmethod
    def open_source(cls, path: Path | str, kind: RunKind) -> RunFolder:
        """Lock ``resume=path`` (an existing run folder read by this run) and recover its leftovers."""
        path = Path(path)
        if not os.access(path, os.W_OK):  # a read-only copy: nobody writes it, nothing to recover
            return cls(path, kind, None, created=False)
        folder = cls(path, kind, cls._lock(path, kind, "resume"), created=False)
        try:
            recover_folder(path)
        except BaseException:
            folder.close()
            raise
        return folder

    def _check(self, state: State, overwrite: bool, resuming: bool) -> None:
        program, path = self.kind.program, self.path
        if state == "foreign":
            run = path / RUN
            if run.is_file() and _read_json(run) is None:  # ours or not, overwrite=true deletes only what is ours
                raise RunFolderError(
                    f"out={path}: its {RUN} is not readable JSON, so the folder cannot be told for a {program} run "
                    f"folder; nothing was changed: remove {run} to reuse the folder, or choose another out="
                )
            raise RunFolderError(
                f"out={path} is not empty and not a {program} run folder: choose a new or empty folder"
            )
        if state == "new" or overwrite or resuming:
            return
        what = "a finished run" if state == "finished" else "an unfinished (interrupted) run"
        raise RunFolderError(
            f"out={path} holds {what}: continue it with resume={path}, replace it with overwrite=true, "
            "or choose another out="
        )

    # ------------------------------------------------------------------------- the run
    def begin(self, argv: list[str], keep: tuple[str, ...] = ()) -> str:
        """The run's work starts: remove the summary, then everything else but ``keep`` (what a
        continued run reads on), and write ``run.json``; returns the new run id."""
        (self.path / SUMMARY).unlink(missing_ok=True)
        for entry in sorted(self.path.iterdir()):
            if entry.name not in (LOCK, *keep):
                _remove(entry)
        self.run_id = uuid.uuid4().hex
        write_json(
            self.path / RUN,
            {
                "program": self.kind.program,
                "run_id": self.run_id,
                "command": shlex.join([self.kind.program, *argv]),
                "started": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
                "pid": os.getpid(),
                "host": socket.gethostname(),
            },
        )
        return self.run_id

    def commit(self, summary: dict) -> dict:
        """Write ``summary.json`` (with the run id) as the last file of the run; returns what was written."""
        if self.run_id is None:
            raise RuntimeError("commit before begin")
        summary = {"run_id": self.run_id, **summary}
        write_json(self.path / SUMMARY, summary)
        return summary

    def close(self) -> None:
        """Release the lock. A folder this process wrote no work into is left as it found it: removed
        if this process created it, else without the lock and ``run.json``."""
        if self._fd is None:
            return
        try:
            names = {entry.name for entry in self.path.iterdir()} if self.path.is_dir() else set()
            if self._created and names <= {LOCK, RUN}:
                shutil.rmtree(self.path, ignore_errors=True)
            else:
                if names <= {LOCK, RUN} and self.run_id is not None:
                    (self.path / RUN).unlink(missing_ok=True)
                (self.path / LOCK).unlink(missing_ok=True)
        finally:
            os.close(self._fd)
            self._fd = None

    def __exit__(self, *exc) -> None:
        self.close()


def open_on_main(opener: Callable[[], RunFolder]) -> RunFolder | None:
    """``opener()`` on rank 0 (None elsewhere); under torchrun its error is raised on every rank, so no
    rank waits in a collective for one that stopped."""
    folder, error = None, None
    if distributed.is_main():
        try:
            folder = opener()
        except RunFolderError as err:
            error = str(err)
    error = distributed.broadcast_object(error)
    if error is not None:
        raise RunFolderError(error)
    return folder
