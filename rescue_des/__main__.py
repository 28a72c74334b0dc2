"""``python -m rescue_des`` runs the CLI, as the console script does (``console.main``: Ctrl-C and
SIGTERM are one line from its first import on)."""

import sys

from rescue_des.console import main

sys.exit(main())
