"""puckapp: ice-hockey shot accuracy from a short motion capture and a 6-DOF puck flight model."""

__version__ = "0.1.0"
