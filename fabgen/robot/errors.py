"""The error of the robot front end."""


class RobotError(ValueError):
    """A robot, joint or link that does not exist or cannot be handled."""
