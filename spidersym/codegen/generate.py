"""``spidersym codegen``: the generated files, written without half-written files, and checked for staleness.

:func:`package_files` is the one emission of every generated file the project checks in: the NumPy kernels, the
C backend's parametric sources and the firmware bundle of ``generated/`` (the same templates and signature
table, one run). :func:`update_package` writes them all (``python -m spidersym.codegen --update``) and
:func:`check_package` diffs them all (``--check``, and ``tests/test_codegen.py``), so neither folder is ever
written or checked without the other. :func:`write_sources` puts files into a folder, each replaced
atomically; :func:`check_sources` diffs a folder.
"""

from __future__ import annotations

import difflib
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import CodegenError
from ..model import SpiderModel
from .c_sources import c_sources
from .numpy_kernels import numpy_kernels_source

__all__ = ["package_files", "update_package", "check_package", "write_sources", "check_sources", "PACKAGE", "REPO"]

#: The package's folder, and the repository's (where ``generated/`` lives).
PACKAGE = Path(__file__).resolve().parents[1]
REPO = PACKAGE.parent


def package_files() -> dict[Path, str]:
    """Every checked-in generated file, by absolute path: the NumPy kernels, the C backend's parametric sources,
    and the firmware bundle of ``generated/`` (the default model, specialised)."""
    model = SpiderModel.default()
    out = {PACKAGE / "kernels" / "generated.py": numpy_kernels_source()}
    out.update({PACKAGE / "backends" / "c" / "src" / name: text for name, text in c_sources(model).items()})
    out.update({REPO / "generated" / name: text for name, text in c_sources(model, specialise=True).items()})
    return out


def _by_folder(files: dict[Path, str]) -> dict[Path, dict[str, str]]:
    out: dict[Path, dict[str, str]] = {}
    for path, text in files.items():
        out.setdefault(path.parent, {})[path.name] = text
    return out


def update_package() -> dict[Path, int]:
    """Rewrite every checked-in generated file from one :func:`package_files`; the files written, by folder."""
    folders = _by_folder(package_files())
    for folder, files in folders.items():
        write_sources(folder, files)
    return {folder: len(files) for folder, files in folders.items()}


def check_package() -> str:
    """Unified diff of every checked-in generated file against one :func:`package_files` (empty when none is
    stale)."""
    return "".join(check_sources(folder, files) for folder, files in _by_folder(package_files()).items())


def write_sources(out_dir: str | os.PathLike[str], files: dict[str, str]) -> Path:
    """Write ``files`` into ``out_dir`` (created if missing): all are written to a temporary folder
    beside it first, then moved in one by one with an atomic rename, so a failure leaves no
    half-written file."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise CodegenError(f"output folder {str(out)!r} is a file, not a folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
        tmp.chmod(0o755)
    except OSError as exc:
        raise CodegenError(f"cannot create output folder {str(out)!r}: {exc.strerror}") from exc
    try:
        for name, text in files.items():
            (tmp / name).write_text(text, encoding="utf-8")
        if not out.exists():
            tmp.rename(out)
            return out
        for name in files:
            os.replace(tmp / name, out / name)
    except OSError as exc:
        raise CodegenError(f"cannot write into {str(out)!r}: {exc.strerror}") from exc
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out


def check_sources(out_dir: str | os.PathLike[str], files: dict[str, str]) -> str:
    """Unified diff between ``out_dir`` and ``files`` (empty when up to date)."""
    out = Path(out_dir)
    diff: list[str] = []
    for name, text in files.items():
        path = out / name
        old = path.read_text(encoding="utf-8") if path.is_file() else ""
        if old != text:
            if not path.is_file():
                diff.append(f"missing file: {path}\n")
            diff.extend(
                difflib.unified_diff(
                    old.splitlines(keepends=True), text.splitlines(keepends=True), f"{path} (on disk)", f"{path} (generated)"
                )
            )
    return "".join(diff)
