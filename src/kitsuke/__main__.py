"""``python -m kitsuke``: the ``kitsuke`` command."""

from kitsuke.cli import main

raise SystemExit(main())
