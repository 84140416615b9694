"""How every engine draws the task, so that frames from different engines can be set side by side.

One camera convention: beside the staircase on the robot's right (the -y side), looking along +y,
so that the robot climbs from left to right; 3 m from the chassis, which it follows, 15 degrees
above it, with a 45 degree vertical field of view.  One colour per kind of part.
"""

CAMERA_DISTANCE = 3.0  # m from the chassis centroid
CAMERA_ELEVATION = 15.0  # degrees above the horizontal, looking down
CAMERA_FOV = 45.0  # vertical field of view, degrees

RGBA = {
    "chassis": (0.3, 0.5, 0.8, 1.0),
    "flipper": (0.8, 0.4, 0.1, 1.0),
    "wheel": (0.15, 0.15, 0.15, 1.0),
    "stair": (0.7, 0.7, 0.65, 1.0),
    "ground": (0.5, 0.55, 0.5, 1.0),
}


def rgba(part: str) -> str:
    """The colour as an MJCF ``rgba`` attribute value."""
    return " ".join(f"{c:g}" for c in RGBA[part])
