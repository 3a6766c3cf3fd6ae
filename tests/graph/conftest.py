"""Fixtures for in-process node-graph tests: an isolated rclpy context."""

from __future__ import annotations

import os
import time
from typing import Callable

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor


class Graph:
    """An rclpy context with one executor; nodes added with :meth:`add`."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, node):
        """Spin ``node`` on the executor; returns it."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Spin until ``predicate()`` holds; False after ``timeout_s`` of wall time."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def close(self) -> None:
        """Destroy the nodes (a recorder finishes its bag) and shut the context down."""
        for node in reversed(self.nodes):
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def graph():
    """An isolated in-process graph (the domain id comes from tests/conftest.py)."""
    g = Graph()
    try:
        yield g
    finally:
        g.close()
