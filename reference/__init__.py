"""Independent reference solutions. This package never imports :mod:`sph`."""
