"""Verification case modules; importing this package registers them all."""

from verification.cases import advection, operators  # noqa: F401
