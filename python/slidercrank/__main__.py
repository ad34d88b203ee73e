"""``python -m slidercrank``: the command line (see :mod:`slidercrank.cli`)."""

from slidercrank.cli import main

raise SystemExit(main())
