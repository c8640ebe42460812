"""``python -m shipid ...`` is the ``shipid`` command."""
from shipid.engine.cli import main

raise SystemExit(main())
