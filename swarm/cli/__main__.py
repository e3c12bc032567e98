"""`python -m swarm.cli`: what the launcher runs for each child process."""

import sys

from swarm.cli.main import main

sys.exit(main())
