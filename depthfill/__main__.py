"""``python -m depthfill ...``: the same command line as the ``depthfill`` script."""
import sys

from .cli import main

sys.exit(main())
