"""Reliability: fault scenarios with separate processes and the reliability report."""
