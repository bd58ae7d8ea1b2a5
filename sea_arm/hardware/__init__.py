"""The hardware backend: Dynamixel servos and the spring encoder on a real (or emulated) bus."""
