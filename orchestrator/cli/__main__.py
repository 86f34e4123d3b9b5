"""``python -m pneumaroll.orchestrator.cli``."""
import sys

from . import main

if __name__ == "__main__":  # not on a plain import
    sys.exit(main())
