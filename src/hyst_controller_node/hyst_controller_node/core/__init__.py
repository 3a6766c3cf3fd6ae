"""Pure control cores of the bench (no rclpy): setpoints, PID, force split,
current compensation, and the stage and fixed-target controllers."""
