"""``python -m pantocat``: the same command line as the ``pantocat`` script."""
from .launch import main

raise SystemExit(main())
