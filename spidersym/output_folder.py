"""Output folders and files written whole or not at all: never half-written, never a mix of two runs.

:func:`output_folder` stages every file in a hidden folder on the target's own filesystem (beside the target, or
inside it where the target is a mount point), then swaps it in: the old folder is renamed away, the new one
renamed into place, the old one removed; a mount point's files are replaced one by one and a previous run's
files that this run does not write are removed. Anything that stops the writing removes the staged folder (and
the parent folders it created). A folder that exists must be empty or hold a run of spidersym (its marker file):
spidersym never replaces a folder of other files. :func:`write_file` does the same for one file (a temporary
file beside it, then a rename).

Signals (:mod:`spidersym.signals`): while the writing runs, SIGTERM and SIGHUP raise
:class:`~spidersym.signals.Terminated` and SIGINT KeyboardInterrupt, so that the cleanups run; they wait while a
temporary folder or file is made and while it is put in place (``Terminated.written`` then names the output).
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import ValidationError
from .signals import deferred_signals, raise_received, signals_as_exceptions

__all__ = ["MARKER", "check_output_folder", "check_output_file", "output_folder", "write_file"]

#: The file that marks a folder written by spidersym.
MARKER = ".spidersym-run"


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
        Terminated: SIGTERM or SIGHUP while writing (nothing is written), or SIGTERM, SIGHUP or SIGINT during the
            swap (``written`` is the folder: the new run is in place).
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
        Terminated: SIGTERM or SIGHUP while writing (nothing is written), or SIGTERM, SIGHUP or SIGINT during the
            rename (``written`` is the file: it is in place).
        KeyboardInterrupt: Ctrl-C while writing (nothing is written).
    """
    out = check_output_file(path, what)
    if exclusive and os.path.lexists(out):
        raise ValidationError(f"{what} {str(path)!r} exists; it is not replaced (remove it or name another file)")
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    tmp: str | None = None
    fd: int | None = None
    try:
        with signals_as_exceptions():  # (SIGTERM too: the temporary file goes)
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
