"""ringdot: visible-light indoor positioning with ring/dot LED beacons."""

__version__ = "0.1.0"
