"""``python -m spidersym.codegen --update | --check``: rewrite or check every generated file the project checks in."""

from __future__ import annotations

import argparse
import sys

from .generate import check_package, update_package


def main(argv=None) -> int:
    """Rewrite (``--update``) or check (``--check``, exit 1 with a diff when stale) the generated files."""
    p = argparse.ArgumentParser(prog="python -m spidersym.codegen", description=__doc__)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--update", action="store_true", help="rewrite every generated file")
    g.add_argument("--check", action="store_true", help="exit 1 with a diff where one is stale")
    args = p.parse_args(argv)
    if args.check:
        diff = check_package()
        sys.stdout.write(diff)
        return 1 if diff else 0
    for folder, n in update_package().items():
        print(f"wrote {n} files to {folder}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
