"""``python -m train.cli``: the ``brake`` program."""

from . import main

raise SystemExit(main())
