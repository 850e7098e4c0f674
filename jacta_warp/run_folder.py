"""The run folder of a jacta-plan or jacta-train run: exclusive lock, manifest, overwrite rule, commit marker.

A run folder holds, besides the command's own outputs:

    .lock         flock'ed exclusively by the one process writing the folder (removed when it ends)
    run.json      written when the run's work begins: program, run id, command, start time, and the
                  manifest ``outputs``: the entries runs of this command wrote into the folder
    summary.json  written last, with the same run id: the commit marker of a finished run

A folder is *finished* when its ``summary.json`` carries the run id of its ``run.json`` (a folder
written before run ids existed: when it has a summary at all). Every run removes the summary before
it changes anything else, so a folder with a current summary always holds one complete run.

A run removes only entries of its own command (``.lock``, ``run.json``, ``summary.json``, the manifest's
``outputs``, and their ``*.tmp`` / ``*.old`` leftovers); everything else in the folder (a user's notes,
jacta-deploy-spot's ``deploy/`` reports) is never touched. The manifest lists the command's outputs from
the moment the run begins (so a killed run's outputs are known) and, once the run ends, only those it
left on disk. A folder written before manifests existed (``run.json`` without ``outputs``, or none) is
taken to hold the command's outputs under their usual names (``RunKind.outputs``). An entry named as
one of the command's outputs that the manifest does not list stands in the way of the run: ``open``
refuses the folder, naming it, and changes nothing.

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
from jacta_warp.files import leftover_of, recover_folder, write_json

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


def _plain_name(name: object) -> bool:
    """A name of an entry directly in the folder (no path, nothing that leaves the folder)."""
    return isinstance(name, str) and name not in ("", ".", "..") and "/" not in name and "\0" not in name


def manifest(run: dict | None, kind: RunKind) -> frozenset[str] | None:
    """The entries runs of ``kind`` wrote into a folder whose ``run.json`` holds ``run`` (None: it has none):
    ``.lock``, ``run.json``, ``summary.json`` and the manifest's ``outputs``, or for a folder from before
    manifests the command's usual outputs (``RunKind.outputs``). None when ``outputs`` is not a list of plain
    entry names (the folder cannot be told apart from a foreign one)."""
    outputs = run.get("outputs", kind.outputs) if run is not None else kind.outputs
    if not isinstance(outputs, list | tuple) or not all(_plain_name(name) for name in outputs):
        return None
    return frozenset({LOCK, RUN, SUMMARY, *outputs})


def _written_by(name: str, owned: frozenset[str]) -> bool:
    """Entry ``name`` is one of ``owned`` or a leftover (``*.tmp``, ``*.old``) of one."""
    return name in owned or leftover_of(name) in owned


def folder_state(path: Path, kind: RunKind) -> State:
    """``new`` (absent, empty, or nothing of the command's but a lock file and the ``run.json`` of a run
    killed before it wrote anything), ``finished`` (a current summary), ``unfinished`` (this command's run
    folder without one) or ``foreign`` (anything else)."""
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
    owned = manifest(run, kind)
    if owned is None:
        return "foreign"
    if {name for name in names if _written_by(name, owned)} <= {RUN}:
        return "new"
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
        self.state: State = "new"
        """What ``open`` found in the folder (``folder_state``)."""
        self._fd: int | None = fd
        self._created = created
        self._owned = manifest(_read_json(path / RUN), kind) or frozenset({LOCK})
        """Entries of this command in the folder (``manifest``): the only ones a run may remove."""
        self._run: dict = {}
        """This run's ``run.json`` (after ``begin``)."""
        self._committed = False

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
    def open(
        cls,
        path: Path | str,
        kind: RunKind,
        *,
        overwrite: bool = False,
        resuming: bool = False,
        task: str | None = None,
    ) -> RunFolder:
        """Create (if needed) and lock ``out=path`` and apply the rules of the module docstring;
        ``resuming``: the run continues the run in this folder; ``task``: the task it runs (a folder of
        another task's run is not offered for ``resume=``). Leftovers of an interrupted write or folder swap
        of the command's own entries are recovered first."""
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
            folder.state = folder_state(path, kind)
            folder._check(overwrite, resuming, task)
            recover_folder(path, folder._owned)  # only the command's own entries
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
            recover_folder(path, folder._owned)
        except BaseException:
            folder.close()
            raise
        return folder

    def _check(self, overwrite: bool, resuming: bool, task: str | None) -> None:
        program, path, state = self.kind.program, self.path, self.state
        if state == "foreign":
            run = path / RUN
            if run.is_file() and _read_json(run) is None:  # ours or not, overwrite=true deletes only what is ours
                raise RunFolderError(
                    f"out={path}: its {RUN} is not readable JSON, so the folder cannot be told for a {program} run "
                    f"folder; nothing was changed: remove {run} to reuse the folder, or choose another out="
                )
            if run.is_file() and manifest(_read_json(run), self.kind) is None:
                raise RunFolderError(
                    f"out={path}: the outputs of its {RUN} are not a list of entry names, so nothing in it can be "
                    f"told for a {program} output; nothing was changed: remove {run} to reuse the folder, or "
                    "choose another out="
                )
            raise RunFolderError(
                f"out={path} is not empty and not a {program} run folder: choose a new or empty folder"
            )
        self._check_in_the_way()
        if state == "new" or overwrite or resuming:
            return
        what = "a finished run" if state == "finished" else "an unfinished (interrupted) run"
        other = self.recorded_task()
        if task is not None and other is not None and other != task:
            raise RunFolderError(
                f"out={path} holds {what} of task {other}, not {task}: replace it with overwrite=true, "
                "or choose another out="
            )
        raise RunFolderError(
            f"out={path} holds {what}: continue it with resume={path}, replace it with overwrite=true, "
            "or choose another out="
        )

    def _check_in_the_way(self) -> None:
        """Refuse an entry named as one the run writes (or its leftover) that no run of the command wrote."""
        writes = frozenset({SUMMARY, *self.kind.outputs})
        names = sorted(entry.name for entry in self.path.iterdir())
        for name in names:
            if _written_by(name, writes) and not _written_by(name, self._owned):
                program, output = self.kind.program, leftover_of(name) or name
                raise RunFolderError(
                    f"out={self.path}: {name} was not written by {program} (the manifest in {self.path / RUN} does "
                    f"not list it), and {program} writes {output} there; nothing was changed: move it out of the "
                    "folder, or choose another out="
                )

    def recorded_task(self) -> str | None:
        """The task of the run in the folder, as its ``run.json`` (or an older folder's summary) records it."""
        for name in (RUN, SUMMARY):
            recorded = (_read_json(self.path / name) or {}).get("task")
            if isinstance(recorded, str):
                return recorded
        return None

    # ------------------------------------------------------------------------- the run
    def begin(self, argv: list[str], keep: tuple[str, ...] = (), task: str | None = None) -> str:
        """The run's work starts: remove the summary, then the command's other entries but ``keep`` (what a
        continued run reads on), and write ``run.json`` with the manifest of the outputs this run may write
        (``RunKind.outputs``); returns the new run id. Entries that are not the command's stay."""
        (self.path / SUMMARY).unlink(missing_ok=True)
        for entry in sorted(self.path.iterdir()):
            if entry.name not in (LOCK, RUN, *keep) and _written_by(entry.name, self._owned):
                _remove(entry)
        self.run_id = uuid.uuid4().hex
        self._run = {
            "program": self.kind.program,
            "run_id": self.run_id,
            "task": task,
            "command": shlex.join([self.kind.program, *argv]),
            "started": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "outputs": list(self.kind.outputs),
        }
        write_json(self.path / RUN, self._run)
        self._owned = manifest(self._run, self.kind)
        return self.run_id

    def _record_outputs(self) -> None:
        """Narrow the manifest to the outputs on disk once the run is over, so a file a user later gives one of
        their names is not taken for the run's."""
        outputs = [name for name in self.kind.outputs if (self.path / name).exists()]
        self._run = {**self._run, "outputs": outputs}
        write_json(self.path / RUN, self._run)
        self._owned = manifest(self._run, self.kind)

    def commit(self, summary: dict) -> dict:
        """Write ``summary.json`` (with the run id) as the last file of the run; returns what was written."""
        if self.run_id is None:
            raise RuntimeError("commit before begin")
        self._record_outputs()
        summary = {"run_id": self.run_id, **summary}
        write_json(self.path / SUMMARY, summary)
        self._committed = True
        return summary

    def close(self) -> None:
        """Release the lock. A folder this process wrote no work into is left as it found it: removed if this
        process created it, else without the lock and ``run.json``. Cleaning up is best effort: a folder that
        became read-only keeps its ``.lock`` (released all the same: the next run takes it) and the manifest
        of every output, and the error that ended the run is the one reported."""
        if self._fd is None:
            return
        try:
            names = {entry.name for entry in self.path.iterdir()} if self.path.is_dir() else set()
            if self._created and names <= {LOCK, RUN}:
                shutil.rmtree(self.path, ignore_errors=True)
            elif names <= {LOCK, RUN} and self.run_id is not None:
                (self.path / RUN).unlink(missing_ok=True)
            elif self.run_id is not None and not self._committed:
                self._record_outputs()
            (self.path / LOCK).unlink(missing_ok=True)
        except OSError:
            pass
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
