"""Benchmark commands: they print per-call costs (speed targets live here, not in tests)."""
