"""Verification case modules; importing this package registers them all."""

from verification.cases import (  # noqa: F401
    advection,
    consolidation,
    coupled_erosion,
    coupled_erosion_column,
    coupled_infiltration,
    erosion_column,
    erosion_sterpi,
    geostatic,
    geostatic_slope,
    oedometer,
    operators,
    seepage,
    seepage_strip,
    simple_shear,
)
