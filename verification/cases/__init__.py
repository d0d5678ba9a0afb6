"""Verification case modules; importing this package registers them all."""

from verification.cases import advection, erosion_sterpi, operators, seepage, seepage_strip  # noqa: F401
