"""Real-time controller of the hysteresis HIL bench: position and current loops
with hysteresis compensators.
"""
