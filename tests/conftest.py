"""Test isolation: every test session gets its own ROS domain, localhost only.

Tests that start nodes (in-process or as child processes) inherit these
variables, so parallel test runs on one machine never see each other.
"""

import os
import random

os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 101))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
