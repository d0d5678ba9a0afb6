"""Verification case modules; importing this package registers them all."""

from verification.cases import advection, operators, seepage, seepage_strip  # noqa: F401
