"""`python -m gaitlab.cli`: the `gaitlab` command."""

import sys

from gaitlab.cli.app import main

if __name__ == "__main__":  # not when a worker process re-imports the main module
    sys.exit(main())
