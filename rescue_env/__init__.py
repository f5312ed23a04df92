"""rover-rescue: planetary rovers in PyBullet that detect entrapment and rescue each other."""

__version__ = "0.1.0"
