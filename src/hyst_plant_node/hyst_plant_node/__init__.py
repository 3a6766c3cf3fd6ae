"""Plant emulator of the hysteresis HIL bench: power amplifier, hysteretic
actuators, moving mass and sensors.
"""
