"""Placeholder demo until the planner node lands: a service round trip between real nodes."""

import subprocess
import sys

sys.exit(subprocess.call([sys.executable, "-m", "pytest", "-q", "test/test_interfaces.py"]))
