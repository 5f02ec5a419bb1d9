"""`python -m jaxrod ...`: the command line, as the `jaxrod` script (`jaxrod.frontends.cli`)."""

from .frontends.cli import main

raise SystemExit(main())
