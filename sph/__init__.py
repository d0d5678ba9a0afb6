"""Five-phase SPH for seepage-induced internal erosion (Ma et al., CMAME 401, 2022)."""
