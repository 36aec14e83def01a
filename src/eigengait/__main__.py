"""``python -m eigengait``: the command line, as the ``eigengait`` script."""

import sys

from eigengait.cli.main import main

sys.exit(main())
