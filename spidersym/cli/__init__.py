"""The ``spidersym`` command line (see :mod:`spidersym.cli.main`)."""

from .main import COMMANDS, EXIT, build_parser, main

__all__ = ["COMMANDS", "EXIT", "build_parser", "main"]
