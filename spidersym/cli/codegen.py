"""``spidersym codegen``: the C bundle (kernels, plain C API, manifest, Makefile) for a model, into a folder."""

from __future__ import annotations

HELP = "emit the C of the kinematics and statics (CasADi kernels, a plain C API, manifest, Makefile) into a folder"


def add(sub, formatter) -> None:
    """The subcommand's arguments."""
    p = sub.add_parser("codegen", help=HELP, description=HELP + ". Parametric by default (the model is a run-time parameter "
                       "block: one build serves every design); --specialise folds one model in.", formatter_class=formatter)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; each file replaced atomically, others kept)")
    from .common import MODEL_HELP

    p.add_argument("--model", metavar="FILE", help="the model folded in (--specialise) or of spidersym_default_params(): " + MODEL_HELP)
    p.add_argument("--prefix", help="prefix of every exported C symbol and file name (a C identifier); default none")
    p.add_argument("--specialise", action="store_true", default=None,
                   help="fold the model's lengths and masses into the kernels (firmware); default parametric")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 with a diff when DIR is stale: not what this "
                   "spidersym generates for the build, prefix and model DIR's manifest.json records (unless given here)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run the subcommand."""
    import sys
    import time

    from tqdm import tqdm

    from ..codegen import c_sources, check_sources, write_sources
    from .common import load_model

    _check_out(args.out, args.check)  # (before generating: a bad folder fails at once)
    recorded = _recorded(args.out) if args.check else {}
    specialise = args.specialise if args.specialise is not None else recorded.get("build") == "specialised"
    prefix = args.prefix if args.prefix is not None else recorded.get("prefix", "")
    model = load_model(args.model) if args.model is not None or "model" not in recorded else recorded["model"]
    start = time.perf_counter()
    with tqdm(total=2, desc="codegen", unit="step", delay=1.0, disable=None, file=sys.stderr) as bar:
        bar.set_postfix_str("generating the C")
        files = c_sources(model, specialise=specialise, prefix=prefix)
        bar.update()
        bar.set_postfix_str("comparing" if args.check else "writing")
        diff = check_sources(args.out, files) if args.check else None
        out = None if args.check else write_sources(args.out, files)
        bar.update()
    if args.check:
        if diff:
            sys.stdout.write(diff)
            options = (" --specialise" if specialise else "") + (f" --prefix {prefix}" if prefix else "")
            print(f"spidersym: {args.out} is stale; `spidersym codegen --out {args.out}{options}` (with its model) updates it",
                  file=sys.stderr)
            return 1
        print(f"{args.out}: up to date ({len(files)} files)")
        return 0
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - start:.2f} s: {', '.join(files)}")
    return 0


def _recorded(path: str) -> dict:
    """The build (``"parametric"``/``"specialised"``), prefix and model that DIR's ``manifest.json`` records: what
    ``--check`` compares with unless told otherwise; empty where there is no readable manifest (every file then
    differs)."""
    import json
    from pathlib import Path

    from ..errors import SpiderSymError
    from ..model import SpiderModel

    manifest = next(iter(sorted(Path(path).glob("*manifest.json"))), None)
    try:
        data = json.loads(manifest.read_text(encoding="utf-8")) if manifest is not None else {}
        out = {k: data[k] for k in ("build", "prefix") if isinstance(data.get(k), str)}
        if isinstance(data.get("model"), dict):
            out["model"] = SpiderModel.from_dict(data["model"])
    except (OSError, UnicodeDecodeError, ValueError, SpiderSymError, TypeError):
        return {}  # (an unreadable manifest is a stale folder: the diff says so)
    return out


def _check_out(path: str, check: bool) -> None:
    """``--out``: a name, not the filesystem's root, not the current folder or one holding it (the bundle's files
    would mix with others there), not under a file; with ``check`` an existing folder."""
    import difflib
    from pathlib import Path

    from ..errors import ValidationError

    if not path.strip():
        raise ValidationError("--out must name a folder, got an empty string")
    if check:
        folder = Path(path).expanduser()
        if folder.exists() and not folder.is_dir():
            raise ValidationError(f"--out {path!r} is a file; --check compares a folder codegen wrote (e.g. generated)")
        if not folder.exists():
            near = difflib.get_close_matches(folder.name, [p.name for p in _siblings(folder)], n=1)
            hint = f" (did you mean {str(folder.with_name(near[0]))!r}?)" if near else ""
            raise ValidationError(f"--out {path!r}: no such folder{hint}; --check compares a folder codegen wrote, "
                                  f"and `spidersym codegen --out {path}` without --check writes one")
        return
    resolved = Path(path).expanduser().resolve()
    if resolved == Path(resolved.anchor):
        raise ValidationError(f"--out {path!r} is the filesystem's root; name a folder of its own")
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise ValidationError(f"--out {path!r} is the current folder or holds it; name a folder of its own (e.g. generated)")
    base = next((p for p in resolved.parents if p.exists()), None)
    if base is not None and not base.is_dir():
        raise ValidationError(f"--out {path!r}: {str(base)!r} is a file, not a folder")


def _siblings(path):
    """The folders beside ``path`` (none where its parent cannot be listed)."""
    try:
        return [p for p in path.parent.iterdir() if p.is_dir()]
    except OSError:
        return []
