"""Bring-up of the hysteresis HIL bench: scenarios, launch files, experiment
runner, recorder, replay and analysis.
"""
