"""robocon: a deterministic simulator for the Hills Road RoboCon 2019 game Gold Rush."""

__version__ = "0.1.0"
