"""The compiled coupled step against the same code run as plain Python (``NUMBA_DISABLE_JIT=1``).

A guard against miscompiled parallel loops. numba 0.68 loses the writes into an array read from a
namedtuple's attribute inside a ``prange`` loop (numba issues 5872, 7135, 10338; docs/findings.md F30): the step
then ran with stale densities and reached NaN at its first step. The interpreted run executes every kernel as
written, so the compiled one must agree with it up to the round-off of fast-math (``reassoc``, ``contract``:
sums reordered), which stays far below the tolerance here; a lost write changes a field by O(1).

The column is saturated everywhere. Where the head is zero the comparison cannot work: Gardner's storage C_r
jumps there from phi gamma_w / K_f (1.8e-5 1/m) to phi a (0.36 1/m), so the round-off of fast-math puts a head
of +-1e-17 m on either branch, and the explicit head rates of the two runs then differ 2e4-fold at that particle
(docs/findings.md F28). Otherwise the column is the one :mod:`sph.warmup` compiles (1D and 2D, erosion fields, a traction top, damping and
artificial viscosity), six steps of each head mode after two steps that set the motion going.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

#: Relative tolerance on each field (of its largest magnitude): fast-math reorders sums, which moves a result
#: by a few ulps per step; a lost write moves it by O(1).
TOLERANCE = 1e-9

#: Steps of each head mode.
STEPS = 6

SCRIPT = r"""
import json, sys
import numpy as np
from sph.core.boundaries import FaceCondition
from sph.models.hydraulics import HydraulicModel
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.erosion_settings import ErosionSettings

dim, steps, implicit = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "implicit"
spacing = 0.05
lower, upper = [0.0] * dim, [0.2] * (dim - 1) + [0.5]
mechanical = {"bottom": "fixed", "top": "traction"}
for name in ("left", "right")[: 2 * (dim - 1)]:
    mechanical[name] = "slip"
skeleton = Skeleton(2.0e7, 0.33, 2000.0, load=1.0e4, ramp_duration=0.01, damping=0.02, viscosity_alpha=0.1,
                    self_weight=True)
model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
erosion = ErosionSettings(erosion_law="law1", erosion_coefficient=50.0, ultimate_parameters=(0.05,),
                          critical_gradient=0.0, solid_density=2000.0, inflow_concentration={"top": 0.0})
# saturated throughout (h >= 0.5 m), with an upward flow that erodes: at h = 0 Gardner's storage jumps from
# phi gamma_w / K_f to phi a, 2e4 times larger, and a head of +-1e-17 m takes either branch (see the docstring)
drained = {"top": FaceCondition("head", 0.5), "bottom": FaceCondition("head", 0.8)}
column = CoupledColumn(lower, upper, spacing, 1.3 * spacing, skeleton, model, 0.36, 2.0e8, mechanical, {}, drained,
                       0.0, skin=0.13 * spacing, erosion=erosion, initial_fines=0.2,
                       initial_head=lambda points: 0.8 - 0.6 * points[:, -1])
time_step = 0.5 * column.stable_time_step()
for _ in column.iterate(time_step, [steps], implicit_head=implicit):
    pass
soil = column.interior
fields = {"positions": column.positions[soil], "velocity": column.velocity[soil], "stress": column.stress[soil],
          "acceleration": column.acceleration[soil], "head": column.head[soil], "porosity": column.porosity[soil],
          "volumes": column.volumes[soil], "saturation": column.saturation[soil],
          "conductivity": column.conductivity[soil], "storage": column.storage[soil],
          "saturated_conductivity": column.saturated_conductivity[soil], "carried": column.carried,
          "erosion": column.erosion.fields[:, soil], "erosion_vectors": column.erosion.vectors[:, soil]}
print(json.dumps({name: np.asarray(value).tolist() for name, value in fields.items()}))
"""


def _fields(dim, mode, interpreted):
    environment = dict(os.environ)
    if interpreted:
        environment["NUMBA_DISABLE_JIT"] = "1"
    completed = subprocess.run([sys.executable, "-c", SCRIPT, str(dim), str(STEPS), mode], capture_output=True,
                               text=True, env=environment, check=False, timeout=900)
    assert completed.returncode == 0, completed.stderr[-3000:]
    return {name: np.asarray(value) for name, value in json.loads(completed.stdout.splitlines()[-1]).items()}


@pytest.mark.parametrize("mode", ["explicit", "implicit"])
@pytest.mark.parametrize("dim", [1, 2])
def test_compiled_step_agrees_with_the_interpreted_code(dim, mode):
    compiled = _fields(dim, mode, interpreted=False)
    interpreted = _fields(dim, mode, interpreted=True)
    for name, expected in interpreted.items():
        scale = max(np.max(np.abs(expected)), 1e-300)
        difference = np.max(np.abs(compiled[name] - expected)) / scale
        assert np.all(np.isfinite(compiled[name])), name
        assert difference <= TOLERANCE, f"{name}: compiled and interpreted differ by {difference:.3g} of the largest"
    # the steps moved the soil, so that the comparison is of a state that changed
    assert np.max(np.abs(compiled["velocity"])) > 0.0
