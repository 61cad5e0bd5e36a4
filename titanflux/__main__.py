"""``python -m titanflux`` runs the command line."""

import sys

from titanflux.cli import main

sys.exit(main())
