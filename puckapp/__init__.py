"""puckapp: ice-hockey shot accuracy from a short motion capture and a 6-DOF puck flight model."""

# The one place the version is stated: pyproject reads it (dynamic), and so do the CLI, the FMU and reports.
__version__ = "0.2.0"
