"""``python -m quadwalk``: the command line (:mod:`quadwalk.cli`)."""

from quadwalk.cli import main

raise SystemExit(main())
