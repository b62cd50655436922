"""A sweep's results file: rows streamed into Parquet, always a valid file, resumable.

The rows go to a temporary file beside the target (pyarrow's ``ParquetWriter``, a row group every couple of
seconds). At the end the rows are sorted by ``(design, condition)`` into a second temporary file, which is
renamed over the target in one step; if the run is stopped (Ctrl-C, SIGTERM, an error), the stream is closed
and renamed into place as it is, so the target is a valid Parquet file of every row computed. The file's
key-value metadata holds the spec (``spidersym.spec``, JSON) and the package version (``spidersym.version``);
a resumed run copies the rows of a file of the same spec and version and computes only the others.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._version import __version__
from ..output_folder import check_output_file
from ..signals import deferred_signals
from .columns import METRICS
from .errors import SweepError, require
from .spec import CONDITIONS, MODEL_FIELDS, Spec

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SPEC_KEY", "VERSION_KEY", "schema", "ResultWriter", "read_results", "read_metadata"]

#: Metadata keys of the spec (JSON) and of the version of spidersym that wrote the file.
SPEC_KEY, VERSION_KEY = b"spidersym.spec", b"spidersym.version"


def schema(spec: Spec):
    """The Arrow schema of ``spec``'s rows (its metadata: the spec and the version)."""
    pa = require("pyarrow")
    f64, i64, text = pa.float64(), pa.int64(), pa.string()
    kinds = {"float": f64, "int": i64, "str": text}

    def kind(domain):
        if domain.kind == "vector":
            return pa.list_(pa.list_(f64)) if len(domain.shape) > 1 else pa.list_(f64)
        return kinds[domain.kind]

    cols = [("id", text), ("design", i64), ("condition", i64)]
    cols += [(k, kind(MODEL_FIELDS[k])) for k in spec.model]
    cols += [(k, kind(CONDITIONS[k][0])) for k in spec.conditions]
    cols += [("status", text), ("error", text)] + [(k, f64) for k in METRICS] + [("warnings", text), ("wall_s", f64)]
    return pa.schema(cols, metadata={SPEC_KEY: spec.to_json().encode(), VERSION_KEY: __version__.encode()})


def read_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """``{"spec": mapping, "version": str, "rows": int}`` of a results file.

    Raises:
        SweepError: not a readable Parquet file, or one without a sweep's metadata.
    """
    pq = require("pyarrow.parquet")
    try:
        meta = pq.read_metadata(path)
    except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise SweepError(f"cannot read the results file {str(path)!r}: {exc}") from exc
    kv = meta.metadata or {}
    if SPEC_KEY not in kv:
        raise SweepError(f"{str(path)!r} is a Parquet file but not a sweep's results (no {SPEC_KEY.decode()} in its metadata)")
    return {"spec": json.loads(kv[SPEC_KEY]), "version": kv.get(VERSION_KEY, b"?").decode(), "rows": meta.num_rows}


def read_results(path: str | os.PathLike[str]) -> pd.DataFrame:
    """A results file as a pandas DataFrame; ``df.attrs`` holds its ``spec`` (mapping) and ``version``."""
    pq = require("pyarrow.parquet")
    require("pandas")
    meta = read_metadata(path)
    try:
        df = pq.read_table(path).to_pandas()
    except (OSError, ValueError) as exc:
        raise SweepError(f"cannot read the results file {str(path)!r}: {exc}") from exc
    df.attrs.update(spec=meta["spec"], version=meta["version"])
    return df


class ResultWriter:
    """Rows of one run of ``spec`` into the file ``path`` (or, with ``path=None``, into memory only).

    :meth:`open` checks the target and, with ``resume``, copies an existing file's rows and returns their ids;
    :meth:`add` streams rows; :meth:`finish` (the run is complete) or :meth:`abort` (it stopped) leaves a valid
    file in place. ``flush_s`` [s] and ``flush_rows`` bound how long rows wait in memory before a row group; the
    first rows are written at once (a run stopped early keeps them, and the file shows the run under way).
    """

    def __init__(self, path: str | os.PathLike[str] | None, spec: Spec, *, resume: bool = False,
                 flush_s: float = 2.0, flush_rows: int = 2000):
        self.pa, self.pq = require("pyarrow"), require("pyarrow.parquet")
        self.path = None if path is None else check_output_file(path)
        if self.path is not None and self.path.suffix.lower() != ".parquet":
            raise SweepError(f"the results file {os.fspath(path)!r} does not end in .parquet: the rows are written as "
                             f"Parquet; name it {str(Path(path).with_suffix('.parquet'))!r}")
        self.spec, self.resume = spec, resume
        self.schema = schema(spec)
        self.flush_s, self.flush_rows = flush_s, flush_rows
        self.buffer: list[dict[str, Any]] = []
        self.tables: list = []  # in memory (no path)
        self.tmp: Path | None = None
        self.stream = None
        self.old_rows = 0
        self.new_rows = 0
        self.last = -math.inf  # (the first rows at once)

    def open(self) -> set[str]:
        """Start writing; returns the ids of the rows already done (a resumed file's)."""
        old = self._old()
        if self.path is not None:
            with deferred_signals():
                fd, name = tempfile.mkstemp(prefix=f".{self.path.name}-", suffix=".tmp", dir=self.path.parent)
                os.close(fd)
                self.tmp = Path(name)
            self.stream = self.pq.ParquetWriter(self.tmp, self.schema)
        if old is not None and old.num_rows:
            self._write(old)
            self.old_rows = old.num_rows
        return set() if old is None else set(old.column("id").to_pylist())

    def _old(self):
        """A resumed file's rows, checked to be of this spec and version (``None``: nothing to resume)."""
        if self.path is None or not self.path.exists():
            return None
        if not self.resume:
            raise SweepError(f"{str(self.path)!r} exists; give --resume (resume=True) to compute only its missing rows, "
                             "or remove it or name another file")
        meta = read_metadata(self.path)
        if json.dumps(meta["spec"]) != self.spec.to_json():
            raise SweepError(f"{str(self.path)!r} holds a sweep of another spec ({json.dumps(meta['spec'])}); a resumed run "
                             "needs the same spec: name another file for this one")
        if meta["version"] != __version__:
            raise SweepError(f"{str(self.path)!r} was written by spidersym {meta['version']}, this is {__version__}: "
                             "its rows would mix two versions; name another file")
        table = self.pq.read_table(self.path)
        if not table.schema.equals(self.schema, check_metadata=False):
            raise SweepError(f"{str(self.path)!r} has other columns than this spec's rows; name another file")
        return table.replace_schema_metadata(self.schema.metadata)

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Queue rows; a row group is written every ``flush_s`` seconds or ``flush_rows`` rows."""
        self.buffer += rows
        self.new_rows += len(rows)
        if len(self.buffer) >= self.flush_rows or time.monotonic() - self.last >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        """Write the queued rows as a row group."""
        if self.buffer:
            self._write(self.pa.Table.from_pylist(self.buffer, schema=self.schema))
            self.buffer = []
        self.last = time.monotonic()

    def _write(self, table) -> None:
        if self.stream is not None:
            self.stream.write_table(table)
        else:
            self.tables.append(table)

    def finish(self):
        """The run is complete: every row, sorted by (design, condition), into place; returns them (an Arrow table).
        Signals wait while the file is written; if the sorted copy cannot be written, the stream goes into place."""
        self.flush()
        order = [("design", "ascending"), ("condition", "ascending")]
        if self.stream is None:
            table = self.pa.concat_tables(self.tables) if self.tables else self.schema.empty_table()
            return table.sort_by(order)
        with deferred_signals():
            self.stream.close()
            self.stream = None
            fd, name = tempfile.mkstemp(prefix=f".{self.path.name}-", suffix=".tmp", dir=self.path.parent)
            os.close(fd)
            try:
                table = self.pq.read_table(self.tmp).sort_by(order).replace_schema_metadata(self.schema.metadata)
                self.pq.write_table(table, name)
                _publish(name, self.path)
            except BaseException:
                _publish(self.tmp, self.path)  # valid, only not sorted
                self.tmp = None
                raise
            finally:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(name)
                self._remove_tmp()
        return table

    def abort(self) -> None:
        """The run stopped: the rows so far into place as a valid file (none written: no file). Idempotent."""
        if self.path is None:
            return
        with deferred_signals():
            try:
                if self.stream is not None:
                    self.flush()
            finally:
                if self.stream is not None:
                    self.stream.close()
                    self.stream = None
                    if self.old_rows + self.new_rows:
                        _publish(self.tmp, self.path)
                        self.tmp = None
                self._remove_tmp()

    def _remove_tmp(self) -> None:
        if self.tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.tmp)
            self.tmp = None


def _publish(tmp: str | os.PathLike[str], path: Path) -> None:
    """Rename a finished temporary file over ``path`` (one step), with the permissions of a new file."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)
    os.replace(tmp, path)
