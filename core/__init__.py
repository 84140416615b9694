"""The foundation every part stands on, and which imports none of them: the robot's and the
staircases' spec, the one registry type, the plugins' entry points, and the provenance of a run.
"""
