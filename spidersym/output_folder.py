"""Output folders and files written whole or not at all: never half-written, never a mix of two runs.

:func:`output_folder` stages every file in a hidden folder on the target's own filesystem (beside the target, or
inside it where the target is a mount point), then swaps it in: the old folder is renamed away, the new one
renamed into place, the old one removed; a mount point's files are replaced one by one and a previous run's
files that this run does not write are removed. Termination signals (SIGTERM, SIGHUP, SIGINT) wait while a staging
folder is made and while the swap runs, and anything that stops the writing removes the staged folder (and the
parent folders it created). A folder that exists must be empty or hold a run of spidersym (its marker file):
spidersym never replaces a folder of other files. :func:`write_file` does the same for one file (a temporary
file beside it, then a rename).

While the writing runs, SIGTERM (or SIGHUP) raises :class:`Terminated` (:func:`signals_as_exceptions`) so that the cleanups
run; its ``written`` says whether the output was already in place when the signal came.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

from .errors import ValidationError

__all__ = ["MARKER", "Terminated", "check_output_folder", "check_output_file", "output_folder", "write_file", "raise_received",
           "signals_as_exceptions", "deferred_signals"]

#: The file that marks a folder written by spidersym.
MARKER = ".spidersym-run"


class Terminated(BaseException):
    """A termination signal (SIGTERM, or SIGINT while a swap was running) stopped the program.

    A :class:`BaseException` like :class:`KeyboardInterrupt`, so that no ``except Exception`` on the way turns it
    into another error.

    Attributes:
        signum: the signal's number.
        written: the output that was already in place when the signal came (``None``: nothing was written).
    """

    def __init__(self, signum: int, written: Path | None = None):
        super().__init__(f"stopped by signal {signal.Signals(signum).name}")
        self.signum = signum
        self.written = written


def _nearest_existing(path: Path) -> Path | None:
    return next((p for p in [path, *path.parents] if os.path.lexists(p)), None)


def _check_parent(path: str | os.PathLike[str], parent: Path, what: str) -> None:
    """The nearest existing folder above the output must be a folder we can write in."""
    base = _nearest_existing(parent)
    if base is None:
        return
    if not base.is_dir():
        raise ValidationError(f"{what} {str(path)!r}: {str(base)!r} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ValidationError(f"{what} {str(path)!r}: cannot write in {str(base)!r} (permission denied or a read-only filesystem)")


def check_output_folder(path: str | os.PathLike[str], what: str = "--out") -> Path:
    """``path`` as an output folder, refusing what would lose or mix files (see the module docstring).

    Raises:
        ValidationError: an empty name, the filesystem's root, the current folder or one of its parents, a file,
            a folder of other files, a parent that is a file, or a folder that cannot be written.
    """
    if not str(path).strip():
        raise ValidationError(f"{what} must name a folder, got an empty string")
    if "\0" in str(path):
        raise ValidationError(f"{what} {str(path)!r} has a NUL character")
    out = Path(path).expanduser()
    resolved = out.resolve()
    if resolved == Path(resolved.anchor):
        raise ValidationError(f"{what} {str(path)!r} is the filesystem's root; name a folder of its own")
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise ValidationError(f"{what} {str(path)!r} is the current folder or holds it; name a new folder")
    if not (out.is_dir() and os.path.ismount(out)):  # (a mount point is written from inside)
        _check_parent(path, resolved.parent, what)
    if out.exists() and not out.is_dir():
        raise ValidationError(f"{what} {str(path)!r} is a file, not a folder")
    if out.is_dir():
        if any(out.iterdir()) and not (out / MARKER).exists():
            raise ValidationError(f"{what} {str(path)!r} exists and holds other files (no {MARKER} of a spidersym run); "
                                  "name a new or empty folder")
        if not os.access(out, os.W_OK | os.X_OK):  # its files must go (or, on a mount point, be replaced)
            raise ValidationError(f"{what} {str(path)!r}: cannot write in it (permission denied or a read-only filesystem)")
    return out


def check_output_file(path: str | os.PathLike[str], what: str = "--out") -> Path:
    """``path`` as an output file: a name, not a folder, in a folder that exists and can be written."""
    if not str(path).strip():
        raise ValidationError(f"{what} must name a file, got an empty string")
    if "\0" in str(path):
        raise ValidationError(f"{what} {str(path)!r} has a NUL character")
    out = Path(path).expanduser()
    if out.is_dir() or str(path).endswith(os.sep):
        raise ValidationError(f"{what} {str(path)!r} is a folder; give a file name")
    parent = out.parent
    base = _nearest_existing(parent.resolve())
    if base is not None and not base.is_dir():
        raise ValidationError(f"{what} {str(path)!r}: {str(base)!r} is a file, not a folder")
    if not parent.is_dir():
        raise ValidationError(f"{what} {str(path)!r}: the folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValidationError(f"{what} {str(path)!r}: cannot write in {str(parent)!r} (permission denied or a read-only filesystem)")
    return out


#: The signal records of the active :func:`signals_as_exceptions` blocks, one list each: a signal goes into every
#: record, and an exception Python ignored where it could not propagate (a finaliser, an import lock's release) is
#: found there before an output is put in place (:func:`raise_received`). A record leaves with its block.
_ACTIVE: list[list[int]] = []
#: The signals that stop a run as :class:`Terminated` (SIGTERM; SIGHUP, a closed terminal, where there is one).
TERMINATING = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


@contextlib.contextmanager
def signals_as_exceptions() -> Iterator[None]:
    """SIGTERM (and SIGHUP) raises :class:`Terminated` in the main thread while this is active (so cleanups run), and SIGINT
    :class:`KeyboardInterrupt` as by default; both are recorded for :func:`raise_received` (SIGINT only where its
    handler was Python's default: a caller's own is left alone)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    record: list[int] = []

    def handler(signum, _frame):
        for r in _ACTIVE:
            r.append(signum)
        raise Terminated(signum)

    def interrupt(signum, frame):
        for r in _ACTIVE:
            r.append(signum)
        signal.default_int_handler(signum, frame)

    previous = {s: signal.getsignal(s) for s in TERMINATING}  # (read first: a signal from here on finds the finally below)
    previous_int = signal.getsignal(signal.SIGINT)
    own_int = previous_int is signal.default_int_handler
    try:
        _ACTIVE.append(record)
        for s in TERMINATING:
            signal.signal(s, handler)
        if own_int:
            signal.signal(signal.SIGINT, interrupt)
        yield
    finally:
        _restore(previous, previous_int if own_int else None, record)


def _restore(previous: dict, previous_int, record: list[int]) -> None:
    """The handlers as they were and ``record`` gone, to the end even where a signal comes meanwhile (its exception,
    the first of them, is raised once all is done)."""
    stopped: BaseException | None = None
    while True:
        try:
            for s, h in previous.items():
                signal.signal(s, h)
            if previous_int is not None:
                signal.signal(signal.SIGINT, previous_int)
            _ACTIVE[:] = [r for r in _ACTIVE if r is not record]
            break
        except (KeyboardInterrupt, Terminated) as exc:
            stopped = stopped or exc
    if stopped is not None:
        raise stopped


def raise_received() -> None:
    """Raise :class:`KeyboardInterrupt` (SIGINT) or :class:`Terminated` (SIGTERM) where a signal came while an active
    :func:`signals_as_exceptions` block was, even though the exception it raised was ignored on the way."""
    for record in _ACTIVE:
        if record:
            if record[0] == signal.SIGINT:
                raise KeyboardInterrupt
            raise Terminated(record[0])


@contextlib.contextmanager
def deferred_signals(written: Path | None = None) -> Iterator[None]:
    """SIGTERM, SIGHUP and SIGINT wait until the block ends; then the first one raises :class:`Terminated` (``written``:
    what the block has put in place)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _f: pending.append(signum)) for s in (*TERMINATING, signal.SIGINT)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if pending:
        raise Terminated(pending[0], written)


def _fail(out: Path, exc: OSError, what: str = "the output folder") -> ValidationError:
    return ValidationError(f"cannot write {what} {str(out)!r}: {exc.strerror or exc}")


def _make_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; returns the folders created, deepest first."""
    missing = []
    for p in [folder, *folder.parents]:
        if os.path.lexists(p):
            break
        missing.append(p)
    folder.mkdir(parents=True, exist_ok=True)
    return missing


def _remove_empty(folders: list[Path]) -> None:
    for p in folders:  # deepest first
        try:
            p.rmdir()
        except OSError:
            break


@contextlib.contextmanager
def output_folder(path: str | os.PathLike[str], what: str = "--out") -> Iterator[Path]:
    """Stage an output folder: yields the staging folder to write into; on success it becomes ``path`` (see the
    module docstring), on any exception it is removed and ``path`` is left as it was.

    Raises:
        ValidationError: the checks of :func:`check_output_folder`, or a write that fails.
        Terminated: SIGTERM while writing (nothing is written), or SIGTERM/SIGINT during the swap (``written``
            is the folder: the new run is in place).
        KeyboardInterrupt: Ctrl-C while writing (nothing is written), also where its exception was swallowed on
            the way (:func:`raise_received`).
    """
    out = check_output_folder(path, what)
    if out.is_symlink():  # write the folder it points to (renaming the link would leave the old run behind)
        out = out.resolve()
    mount = out.is_dir() and os.path.ismount(out)
    created: list[Path] = []
    stage: Path | None = None
    done = False
    try:
        with signals_as_exceptions():
            with deferred_signals():  # the staging folder is never made without being known here
                try:
                    created = _make_parents(out.parent)
                    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}-new-", dir=out if mount else out.parent))
                    stage.chmod(0o755)
                except OSError as exc:
                    raise _fail(out, exc) from exc
            try:
                yield stage
                (stage / MARKER).write_text("written by spidersym\n")
            except OSError as exc:
                raise _fail(out, exc) from exc
            raise_received()  # (a signal whose exception was swallowed on the way: nothing is put in place)
        with deferred_signals(written=out):
            try:
                _swap(stage, out, mount)
            except OSError as exc:
                raise _fail(out, exc) from exc
            done = True
    finally:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        if not done:
            _remove_empty(created)


def _swap(stage: Path, out: Path, mount: bool) -> None:
    if mount:  # a mount point cannot be renamed: replace its files one by one, remove the previous run's others
        new = {p.name for p in stage.iterdir()}
        for p in out.iterdir():
            if p.name not in new and p != stage and not p.name.startswith("."):
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
        for name in sorted(new):
            os.replace(stage / name, out / name)
        return
    if not out.exists():
        os.rename(stage, out)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}-old-", dir=out.parent))
    os.rmdir(old)
    os.rename(out, old)
    try:
        os.rename(stage, out)
    except OSError:
        os.rename(old, out)  # put the previous run back
        raise
    shutil.rmtree(old, ignore_errors=True)
    if old.exists():  # a file that would not go (permissions changed under us): say so rather than leave it quietly
        raise OSError(errno.EACCES, f"the new run is in place but the previous one could not be removed from {str(old)!r}")


def write_file(path: str | os.PathLike[str], data: str | bytes, what: str = "--out", *, exclusive: bool = False) -> Path:
    """``data`` into the file ``path``, whole or not at all: a temporary file beside it, then a rename (with
    ``exclusive``, a file that exists is not replaced). Returns the path.

    Raises:
        ValidationError: the checks of :func:`check_output_file`, an existing file with ``exclusive``, a failed write.
        Terminated: SIGTERM or SIGINT during the rename (``written`` is the file: it is in place).
    """
    out = check_output_file(path, what)
    if exclusive and os.path.lexists(out):
        raise ValidationError(f"{what} {str(path)!r} exists; it is not replaced (remove it or name another file)")
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    tmp: str | None = None
    fd: int | None = None
    try:
        with deferred_signals():  # the temporary file is never made without being known here
            fd, tmp = tempfile.mkstemp(prefix=f".{out.name}-", suffix=".tmp", dir=out.parent)
        with os.fdopen(fd, "wb") as fh:
            fd = None
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        raise_received()  # (a signal whose exception was swallowed on the way: nothing is put in place)
        with deferred_signals(written=out):
            if exclusive:
                _link_new(tmp, out, what, path)
            else:
                os.replace(tmp, out)
            tmp = None
    except OSError as exc:
        raise _fail(out, exc, "the file") from exc
    finally:
        if fd is not None:
            with contextlib.suppress(OSError):
                os.close(fd)
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    return out


def _link_new(tmp: str, out: Path, what: str, path) -> None:
    """``tmp`` to ``out`` where ``out`` does not exist (a hard link: no race with another writer)."""
    try:
        os.link(tmp, out)
    except FileExistsError:
        raise ValidationError(f"{what} {str(path)!r} exists; it is not replaced (remove it or name another file)") from None
    except OSError:  # a filesystem without hard links
        if os.path.lexists(out):
            raise ValidationError(f"{what} {str(path)!r} exists; it is not replaced (remove it or name another file)") from None
        os.replace(tmp, out)
        return
    os.unlink(tmp)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
