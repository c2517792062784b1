"""Building a results file under a temporary name: ``.NAME.tmp-PID`` beside it, renamed into
place when complete, so a reader never meets a half-made file.

Every gaitjax store creates its files through :func:`creating`. A process killed while it
builds one (SIGKILL, a power cut) leaves its temporary file behind; the next file created in
that directory removes every such leftover of a process that no longer exists
(:func:`remove_stale`). A temporary file of a live process, of a process of another user, or
one whose HDF5 lock is held (a writer on another host of a shared file system) is left alone,
and so is anything that is not an HDF5 file (or empty). SIGTERM during the creation removes
the temporary file before the process ends (with the status of SIGTERM, as before).
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import threading

#: the temporary name of ``NAME`` is ``.NAME.tmp-PID``
TMP_RE = re.compile(r"^\.(?P<name>.+)\.tmp-(?P<pid>\d+)$")
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def refuse_spec(path, spec_path: str | None) -> None:
    """A results file is never written over a spec: ``path`` ending in ``.toml``, or the file
    ``spec_path`` itself under any name (a link), is refused (UserError)."""
    from gaitjax.errors import UserError

    path = os.fspath(path)
    same = False
    if spec_path and os.path.exists(path):
        try:
            same = os.path.samefile(path, spec_path)
        except OSError:
            same = False
    if same or path.lower().endswith(".toml"):
        what = "is the spec file" if same else "ends in .toml"
        raise UserError(f"{path}: {what}; a spec is never overwritten by results: choose "
                        "another output file (ending in .h5)")


def tmp_name(path: str, pid: int | None = None) -> str:
    """The temporary file ``path`` is built in (same directory)."""
    parent, base = os.path.split(os.path.abspath(path))
    return os.path.join(parent, f".{base}.tmp-{os.getpid() if pid is None else pid}")


def _alive(pid: int) -> bool:
    if pid <= 0:
        return True  # not a process id we can judge: leave the file alone
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # exists (another user's), or cannot tell
    return True


def _looks_like_ours(path: str) -> bool:
    """Empty, or an HDF5 file (gaitjax's temporary files are HDF5 from their first bytes)."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(_HDF5_SIGNATURE))
    except OSError:
        return False
    return head in (b"", _HDF5_SIGNATURE)


def _locked(path: str) -> bool:
    """Whether another process holds the file's HDF5 lock (a writer still building it)."""
    import h5py

    from gaitjax.store.sweep_read import is_lock_error

    try:
        with h5py.File(path, "r"):
            return False
    except OSError as e:
        return is_lock_error(e)
    except Exception:  # noqa: BLE001 - an unreadable leftover is not a writer's
        return False


def remove_stale(directory: str) -> list[str]:
    """Remove the temporary files (``.NAME.tmp-PID``) in ``directory`` whose process no longer
    exists; returns the paths removed. Never raises: a file that cannot be removed stays."""
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    me = os.getpid()
    for e in entries:
        m = TMP_RE.match(e.name)
        if m is None:
            continue
        pid = int(m.group("pid"))
        try:
            if pid == me or not e.is_file(follow_symlinks=False) or _alive(pid):
                continue
        except OSError:
            continue
        if not _looks_like_ours(e.path) or _locked(e.path):
            continue
        try:
            os.remove(e.path)
            removed.append(e.path)
        except OSError:
            pass
    return removed


class _Terminated(BaseException):
    """SIGTERM arrived while a file was being created (raised by the temporary handler)."""


@contextlib.contextmanager
def _sigterm_cleans_up():
    """While in the block, SIGTERM raises :class:`_Terminated` (so the temporary file is removed)
    where the process would otherwise die at once; outside the main thread, or where SIGTERM
    already has a handler, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        old = signal.getsignal(signal.SIGTERM)
    except (ValueError, OSError):
        old = None
    if old is not signal.SIG_DFL:
        yield
        return

    def handler(signum, frame):
        raise _Terminated()

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def creating(path: str):
    """Build ``path`` atomically: yields the temporary name to write; on success it is renamed
    to ``path``, on any failure (or SIGTERM) it is removed. Stale temporary files of dead
    processes in the same directory are removed first (:func:`remove_stale`)."""
    parent = os.path.dirname(os.path.abspath(path))
    remove_stale(parent)
    tmp = tmp_name(path)
    terminated = False
    try:
        with _sigterm_cleans_up():
            try:
                yield tmp
                os.replace(tmp, path)
            except _Terminated:
                terminated = True
                raise
    except BaseException:
        if os.path.lexists(tmp):
            try:
                os.remove(tmp)
            except OSError:
                pass
        if terminated:  # end as SIGTERM would have ended the process
            os.kill(os.getpid(), signal.SIGTERM)
        raise


__all__ = ["TMP_RE", "creating", "refuse_spec", "remove_stale", "tmp_name"]
