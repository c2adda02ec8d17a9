"""Shared test setup: quiet BLAS threads, an isolated ROS graph and a per-session EOM cache."""

import os

# Bundled BLAS/MUMPS threads spin on 2 cores (prototype finding 7); set before numpy loads.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# Keep DDS discovery on this machine and away from other test runs' graphs.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
