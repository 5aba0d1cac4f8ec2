"""``python -m cosim`` works like the ``cosim`` command."""

from cosim.cli import main

raise SystemExit(main())
