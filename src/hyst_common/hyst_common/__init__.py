"""The bench's interface definition, shared by the plant and the controller.

This package plays the role a message package plays on a full ROS install
(custom ``.msg`` packages cannot be built from the Jazzy wheels): it names the
topics, their QoS and channel layout, converts sample times to stamps, and
turns typed parameter dataclasses into declared ROS parameters. It holds no
physics and no control law; :mod:`.jit` and :mod:`.special` are the compiled-kernel
decorator and the special functions both cores compute with.
"""
