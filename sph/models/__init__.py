"""Physical laws of the five-phase soil, each a compiled function of a particle's own state: retention
and permeability (:mod:`~sph.models.hydraulics`, Sec. 2.6), erosion and deposition
(:mod:`~sph.models.erosion`, Sec. 2.7), the suction- and erosion-dependent Drucker-Prager model
(:mod:`~sph.models.drucker_prager`, Sec. 2.8), the skeleton's stress update and stabilisation
(:mod:`~sph.models.mechanics`) and the five-phase volume fractions (:mod:`~sph.models.phases`, Sec. 2.1).
"""
