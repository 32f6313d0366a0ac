"""``python -m vistrack.baselines.cli COMMAND ...``, the same as ``vistrack COMMAND ...``."""

from vistrack.baselines.cli.main import main

raise SystemExit(main())
