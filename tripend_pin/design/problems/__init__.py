"""The report's manoeuvres as problems: boundary conditions, bases, defaults scaled to the robot, spare terms."""
