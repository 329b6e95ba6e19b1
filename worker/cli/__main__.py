"""``python -m worker.cli``: the ``impb`` command without its console script."""

from worker.cli.main import main

raise SystemExit(main())
