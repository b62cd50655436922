"""``python -m spidersym``."""

from .cli import main

raise SystemExit(main())
