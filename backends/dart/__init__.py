"""DART backend: the robot and staircase built as dartpy skeletons from the spec."""

from stairbench.backends.dart.backend import DartBackend

__all__ = ["DartBackend"]
