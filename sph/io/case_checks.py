"""Checks of a case that involve more than one key, and the quantities derived from several keys.

:func:`cross_field_problems` is run by :func:`sph.io.case.load_case` on the sections that validated one key at a
time; it returns every problem as a ``key.path = value: reason`` line. The derived quantities (the particle
count with its ghost layers, the memory per particle, the default ``domain.max_particles``, the snapshot steps)
are public: the runners and the tests use them.
"""

import math
from itertools import pairwise

import numpy as np

from sph.io.quantities import (EXTRA_SECTIONS, OPTIONAL_SECTIONS, PARTICLE_LIMIT, PHYSICS, PHYSICS_SECTIONS,
                               RELATIVE_CONDUCTIVITY_MINIMUM, SHEAR_STRAIN_STEP_LIMIT, SPACING_RESOLUTION)


#: The faces of a box of each dimension, as the case file names them.
BOX_FACES = {1: ("bottom", "top"), 2: ("left", "right", "bottom", "top"),
             3: ("left", "right", "front", "back", "bottom", "top")}


def _unknown_faces(key, faces, dimension):
    """A problem line for each face in ``faces`` that a box of ``dimension`` does not have."""
    known = BOX_FACES[dimension]
    return [f"{key}.{face}: unknown face of a {dimension}D box (use {', '.join(known)})" for face in faces
            if face not in known]


def format_key(location):
    """Dotted key with list indices, e.g. ('domain', 'lower', 0) -> 'domain.lower[0]'."""
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += ("." if text else "") + str(part)
    return text


def raw_value(data, location):
    """The value the user wrote at ``location`` (section, key[, index]), or None when absent."""
    value = data
    for part in location:
        try:
            value = value[part]
        except (KeyError, IndexError, TypeError):
            return None
    return value


def cross_field_problems(data, sections):
    """Problems that involve more than one field, for the sections that validated.

    ``data`` is what the user gave (to quote their values), ``sections`` maps
    section names to validated section models.
    """
    problems = []

    def problem(location, reason):
        value = raw_value(data, location)
        key = format_key(location)
        problems.append(f"{key}: {reason}" if value is None else f"{key} = {value!r}: {reason}")

    info = sections.get("case")
    if info is not None:
        wanted = PHYSICS_SECTIONS[info.physics]
        for name in wanted:
            if name not in data:
                problems.append(f"{name}: missing required section for physics {info.physics!r}")
        for other in PHYSICS[:3] + EXTRA_SECTIONS:
            if other not in wanted and other not in OPTIONAL_SECTIONS.get(info.physics, ()) and other in data:
                problems.append(f"{other}: section not allowed when case.physics = {info.physics!r}")

    domain = sections.get("domain")
    axes_ok = False
    if domain is not None:
        dimension = domain.dimension
        for name in ("lower", "upper"):
            values = getattr(domain, name)
            if len(values) != dimension:
                problem(("domain", name), _length_reason(len(values), dimension))
        if len(domain.lower) == dimension and len(domain.upper) == dimension:
            axes_ok = True
            for axis, (low, high) in enumerate(zip(domain.lower, domain.upper)):
                if not high > low:
                    axes_ok = False
                    problem(("domain", "upper", axis), f"must exceed domain.lower[{axis}] = {low:.10g} m")
            if axes_ok:
                largest = min(high - low for low, high in zip(domain.lower, domain.upper)) / 4.0
                if domain.spacing > largest:
                    problem(
                        ("domain", "spacing"),
                        f"too large: at most (upper - lower) / 4 = {largest:.10g} m on every axis",
                    )

    surface = None if domain is None else domain.ground_surface
    if surface is not None:
        consolidation = sections.get("consolidation")
        if info is not None and info.physics != "consolidation":
            problem(("domain", "ground_surface"), f"a body with a ground surface runs with physics "
                                                  f"'consolidation', not {info.physics!r}")
        elif domain.dimension != 2:
            problem(("domain", "ground_surface"), f"needs a 2D domain (domain.dimension = {domain.dimension})")
        elif consolidation is not None and consolidation.boundaries.get("top") != "free":
            problem(("domain", "ground_surface"), "needs consolidation.boundaries.top = \"free\" (no ghosts above "
                                                  "the surface)")
        if axes_ok and domain.dimension == 2:
            (x_low, z_low), (x_high, z_high) = domain.lower, domain.upper
            if abs(surface.x[0] - x_low) > 1e-9 * (x_high - x_low) or abs(surface.x[-1] - x_high) > 1e-9 * (
                    x_high - x_low):
                problem(("domain", "ground_surface", "x"), f"must run from domain.lower[0] = {x_low:.10g} m to "
                                                           f"domain.upper[0] = {x_high:.10g} m")
            for index, value in enumerate(surface.z):
                if not z_low < value <= z_high:
                    problem(("domain", "ground_surface", "z", index),
                            f"must lie in (domain.lower[1], domain.upper[1]] = ({z_low:.10g}, {z_high:.10g}] m")

    time = sections.get("time")
    if time is not None:
        if not time.end_time > time.time_step:
            problem(("time", "end_time"), f"must exceed time.time_step = {time.time_step:.10g} s")
        if not time.output_times:
            problem(("time", "output_times"), "must list at least one time (s)")
        for index, value in enumerate(time.output_times):
            if value < 0.0 or value > time.end_time:
                problem(("time", "output_times", index), f"must lie in [0, time.end_time = {time.end_time:.10g} s]")
        for index in range(1, len(time.output_times)):
            previous = time.output_times[index - 1]
            gap = time.output_times[index] - previous
            if not gap > 0.0:
                problem(
                    ("time", "output_times", index),
                    f"must be later than time.output_times[{index - 1}] = {previous:.10g} s "
                    "(list the times in increasing order, without repeats)",
                )
            elif gap < time.time_step * (1.0 - 1e-9):
                problem(
                    ("time", "output_times", index),
                    f"must be at least one time step ({time.time_step:.10g} s) after "
                    f"time.output_times[{index - 1}] = {previous:.10g} s",
                )

    advection = sections.get("advection")
    if advection is not None and domain is not None:
        dimension = domain.dimension
        for name in ("velocity", "centre"):
            values = getattr(advection, name)
            if len(values) != dimension:
                problem(("advection", name), _length_reason(len(values), dimension))
        if axes_ok and len(advection.centre) == dimension:
            for axis, value in enumerate(advection.centre):
                low, high = domain.lower[axis], domain.upper[axis]
                if not low <= value <= high:
                    problem(("advection", "centre", axis), f"must lie inside the domain, [{low:.10g}, {high:.10g}] m")


    if time is not None and info is not None and time.integration == "implicit" and info.physics not in (
            "seepage", "erosion", "consolidation"):
        problem(("time", "integration"), f"the implicit mode is available for physics 'seepage', 'erosion' and "
                                         f"'consolidation', not {info.physics!r}")
    if time is not None and time.max_time_step is not None and time.max_time_step < time.time_step:
        problem(("time", "max_time_step"), f"must be at least time.time_step = {time.time_step:.10g} s")

    seepage = sections.get("seepage")
    if seepage is not None:
        if (seepage.initial_water_table is None) == (seepage.initial_profile is None):
            problems.append("seepage: give exactly one of initial_water_table and initial_profile")
        if not seepage.residual_saturation < seepage.saturated_saturation:
            problem(
                ("seepage", "residual_saturation"),
                f"must be below seepage.saturated_saturation = {seepage.saturated_saturation:.10g}",
            )
        if domain is not None:
            problems.extend(_unknown_faces("seepage.boundaries", seepage.boundaries, domain.dimension))
            if axes_ok:
                # the rule of sph.core.boundaries.box_with_ghosts (np.allclose) and a millionth of a spacing
                extents = [high - low for low, high in zip(domain.lower, domain.upper)]
                uneven = [abs(extent / domain.spacing - round(extent / domain.spacing)) > 1e-6
                          or abs(round(extent / domain.spacing) * domain.spacing - extent) > 1e-8 + 1e-9 * extent
                          for extent in extents]
                if any(uneven):
                    problem(("domain", "spacing"),
                            "must divide the box evenly for the ghost boundary layers of seepage")
                if domain.jitter != 0.0:
                    problem(("domain", "jitter"), "must be 0 for seepage (the ghost boundaries need a regular lattice)")
    shear = sections.get("shear")
    soil = sections.get("soil")
    if shear is not None and soil is not None and soil.density is None:
        problems.append("soil.density: simple_shear needs the density of the soil (kg/m^3)")
    if shear is not None and domain is not None:
        if domain.dimension != 2:
            problem(("domain", "dimension"), "must be 2 for simple_shear (plane strain)")
        elif axes_ok:
            smoothing_length = domain.smoothing_ratio * domain.spacing
            if shear.ring_width < 2.0 * smoothing_length * (1.0 - 1e-9):
                problem(("shear", "ring_width"),
                        f"must be at least one kernel support, 2 h = {2 * smoothing_length:.6g} m")
            if any(high - low <= 2.0 * shear.ring_width + domain.spacing
                   for low, high in zip(domain.lower, domain.upper)):
                problem(("shear", "ring_width"), "leaves no free particles in the box")
            counts = [(high - low) / domain.spacing for low, high in zip(domain.lower, domain.upper)]
            if any(abs(c - round(c)) > 1e-6 for c in counts):
                problem(("domain", "spacing"), "must divide the box evenly for simple_shear")

    consolidation = sections.get("consolidation")
    if consolidation is not None and domain is not None and domain.dimension == 3:
        problem(("domain", "dimension"), "must be 1 or 2 for consolidation (the coupled momentum pass has no "
                                         "third component yet)")
    if consolidation is not None and domain is not None:
        for key in ("boundaries", "drained_boundaries"):
            problems.extend(_unknown_faces(f"consolidation.{key}", getattr(consolidation, key), domain.dimension))
        if consolidation.load > 0.0 and "traction" not in consolidation.boundaries.values():
            problem(("consolidation", "load"),
                    "needs a face with the condition \"traction\" in consolidation.boundaries")
        if seepage is not None:
            for key, conditions in (("seepage.boundaries", seepage.boundaries),
                                    ("consolidation.drained_boundaries", consolidation.drained_boundaries)):
                for face, condition in conditions.items():
                    if condition.type == "flux":
                        problems.append(f"{key}.{face}: type 'flux' is not available with consolidation "
                                        "(use 'head' or 'impervious')")
        if time is not None and consolidation.undrained_duration > time.end_time:
            problem(("consolidation", "undrained_duration"), f"must not exceed time.end_time = {time.end_time:.10g} s")

    if soil is not None and consolidation is not None:
        for name in ("young_modulus", "poisson_ratio"):
            if getattr(soil, name) != getattr(consolidation, name):
                problem(("soil", name), f"must equal consolidation.{name} = {getattr(consolidation, name):.10g} "
                                        "(the elastic part of the Drucker-Prager skeleton)")

    erosion = sections.get("erosion")
    if erosion is not None and consolidation is not None:
        if erosion.flow != "transient":
            problem(("erosion", "flow"), "must be 'transient' with consolidation (the coupled head is integrated)")
        if erosion.solid_density != consolidation.solid_density:
            problem(("erosion", "solid_density"),
                    f"must equal consolidation.solid_density = {consolidation.solid_density:.10g} kg/m^3 (one grain)")
    if erosion is not None and domain is not None:
        problems.extend(_unknown_faces("erosion.inflow_concentration", erosion.inflow_concentration,
                                       domain.dimension))
    _derived_problems(sections, problem, axes_ok)
    return problems


# --------------------------------------------------------------------------
# Quantities derived from several keys, checked at load before anything is allocated or written
# --------------------------------------------------------------------------

#: Physics whose particle set has ghost layers round the box (sph.core.boundaries.box_with_ghosts).
GHOST_PHYSICS = ("seepage", "erosion", "consolidation")

#: Resident memory of a run per particle, ghosts included (bytes), with two snapshots:
#: (physics, dimension, "explicit" or "implicit") -> bytes; 1D takes the 2D figure (fewer neighbours, so less).
#: Measured as the peak resident set a run adds to its process after a run of 12 particles per axis (imports,
#: compiled code), sampled from /proc/self/statm every 2 ms; dx = 0.01 m, 20 steps of the shipped case's physics
#: (seepage_infiltration_2d_strip, erosion_column_1d, simple_shear_s00_e00, consolidation_k4_mixture,
#: coupled_erosion_column_1d for consolidation with erosion), NUMBA_NUM_THREADS=1, 200^2 and 500^2 particles
#: in 2D, 35^3 and 60^3 (implicit: 50^3) in 3D. Measured per particle (small, large box):
#: advection 2D 305, 309, 3D 632, 670; seepage 2D 528, 523, 3D 1209, 1220, implicit 2D 3139, 3151,
#: implicit 3D 5850, 6236; erosion 2D 1049, 1051, 3D 1236, 1305, implicit 2D 3365, 3205, implicit 3D 6005, 6435;
#: simple_shear 2D 778, 818; consolidation 2D 1273, 1286, with erosion 1539, 1586, implicit 2D 12291, 15147
#: (the sparse factorisation's fill-in grows with the count), implicit with erosion 12553, 15377. The peaks of
#: ``/usr/bin/time -v`` ("Maximum resident set size") of the small and large runs give the same slopes within
#: 5 % (advection 2D 319, seepage 2D 505 bytes). The table is the largest figure times 1.2, rounded; the
#: implicit consolidation's 20000 holds to about 2e6 particles if its growth (N^0.11) continues.
MEMORY_PER_PARTICLE = {
    ("advection", 2, "explicit"): 370, ("advection", 3, "explicit"): 800,
    ("seepage", 2, "explicit"): 640, ("seepage", 3, "explicit"): 1500,
    ("seepage", 2, "implicit"): 3800, ("seepage", 3, "implicit"): 7500,
    ("erosion", 2, "explicit"): 1300, ("erosion", 3, "explicit"): 1600,
    ("erosion", 2, "implicit"): 4100, ("erosion", 3, "implicit"): 7800,
    ("simple_shear", 2, "explicit"): 1000,
    ("consolidation", 2, "explicit"): 1900, ("consolidation", 2, "implicit"): 20000,
}

#: Memory a case may take under the default ``domain.max_particles`` (bytes): 8 GB, a third of a 24 GB
#: two-core machine, which leaves room for a second run on the other core, the system and the result files.
MEMORY_BUDGET = 8.0e9

#: Fields each runner stores per particle and snapshot besides the positions (sph.simulation.field_names; the
#: largest set, a consolidation with erosion counted at 20 + 2 per axis).
SNAPSHOT_FIELDS = {"advection": 2, "seepage": 8, "erosion": 18, "simple_shear": 9, "consolidation": 22}

#: Copies of each snapshot a run holds at its end: the runner's list, the arrays of the Result and their copy.
SNAPSHOT_COPIES = 3

#: Snapshots in the runs of :data:`MEMORY_PER_PARTICLE`; each further one adds its fields to the estimate.
MEASURED_SNAPSHOTS = 2


def ghost_layers(domain, physics):
    """Number of ghost layers on every face (0 for a physics without ghosts), as sph.core.boundaries makes them:
    ceil((2 h + skin) / dx)."""
    if physics not in GHOST_PHYSICS:
        return 0
    smoothing_length = domain.smoothing_ratio * domain.spacing
    return math.ceil((2.0 * smoothing_length + domain.skin_ratio * smoothing_length) / domain.spacing - 1e-9)


def lattice_counts(domain):
    """Particles per axis of the box, round((upper - lower) / dx) (at least 1), as sph.core.particles.lattice."""
    return [max(round((high - low) / domain.spacing), 1) for low, high in zip(domain.lower, domain.upper)]


def estimated_particles(domain, physics):
    """Number of particles of the case, ghost layers included (an exact integer, however large)."""
    layers = ghost_layers(domain, physics)
    return math.prod(count + 2 * layers for count in lattice_counts(domain))


def memory_per_particle(physics, dimension, integration="explicit", snapshots=MEASURED_SNAPSHOTS):
    """Estimated resident memory of a run per particle (bytes): :data:`MEMORY_PER_PARTICLE` and the snapshots
    beyond :data:`MEASURED_SNAPSHOTS` (8 bytes per field and coordinate, :data:`SNAPSHOT_COPIES` copies)."""
    mode = "implicit" if integration == "implicit" else "explicit"
    per_particle = MEMORY_PER_PARTICLE.get((physics, max(dimension, 2), mode))
    if per_particle is None:  # a combination the loader refuses anyway (simple_shear in 3D, ...): the largest
        per_particle = max(value for (name, _, _), value in MEMORY_PER_PARTICLE.items() if name == physics)
    per_snapshot = 8 * (SNAPSHOT_FIELDS[physics] + dimension) * SNAPSHOT_COPIES
    return per_particle + per_snapshot * max(snapshots - MEASURED_SNAPSHOTS, 0)


def default_particle_limit(physics, dimension, integration="explicit", snapshots=MEASURED_SNAPSHOTS):
    """The default of ``domain.max_particles``: the particles estimated to fit in :data:`MEMORY_BUDGET`."""
    return min(PARTICLE_LIMIT, int(MEMORY_BUDGET // memory_per_particle(physics, dimension, integration,
                                                                       snapshots)))


def whole_steps(times, time_step):
    """The whole step numbers at which the fixed-step runners store the snapshots of ``times`` (s):
    np.rint(times / time_step) as int64, so that a snapshot's time is exactly steps * time_step."""
    return np.rint(np.asarray(times, dtype=np.float64) / time_step).astype(np.int64)


def is_adaptive(physics, integration):
    """Whether the run takes steps of its own length and stops exactly at each output time: the implicit mode of
    seepage and erosion (sph.solvers.implicit_head, sph.solvers.seepage_erosion). The other modes (explicit, and
    consolidation's implicit head, sph.solvers.coupled) take whole steps of time_step."""
    return integration == "implicit" and physics in ("seepage", "erosion")


def _derived_problems(sections, problem, axes_ok):
    """Problems of quantities derived from several keys: the spacing against the coordinates' float64
    resolution, the ghost layers against the box, the particle count and memory against domain.max_particles,
    the step count against time.max_steps, end_time against the last output time, output times that share a
    step, the advection profile's width against the box, and the strain of a simple-shear step."""
    info, domain, time = sections.get("case"), sections.get("domain"), sections.get("time")
    physics = info.physics if info is not None else None

    spacing_ok = axes_ok and domain.spacing <= min(high - low for low, high in zip(domain.lower, domain.upper)) / 4
    if spacing_ok:
        largest = max(abs(value) for value in domain.lower + domain.upper)
        if domain.spacing < SPACING_RESOLUTION * largest:
            problem(("domain", "spacing"), f"must be at least {SPACING_RESOLUTION:g} of the largest coordinate "
                                           f"magnitude, {largest:.10g} m, i.e. {SPACING_RESOLUTION * largest:.3g} m "
                                           "(float64 then keeps the positions to 1e-7 of dx)")
        elif physics is not None:
            layers = ghost_layers(domain, physics)
            counts = lattice_counts(domain)
            if layers and min(counts) < layers:
                problem(("domain", "spacing"),
                        f"the box is {min(counts)} particle{'s' if min(counts) > 1 else ''} across on its narrowest "
                        f"axis, fewer than the {layers} "
                        f"ghost layers of {physics} (2 h + skin = {2 + domain.skin_ratio:g} x domain.smoothing_ratio "
                        f"= {domain.smoothing_ratio:g} spacings) need: take a smaller spacing")
            particles = estimated_particles(domain, physics)
            snapshots = len(time.output_times) if time is not None else MEASURED_SNAPSHOTS
            integration = time.integration if time is not None else "explicit"
            per_particle = memory_per_particle(physics, domain.dimension, integration, snapshots)
            limit = domain.max_particles
            default = ""
            if limit is None:
                limit = default_particle_limit(physics, domain.dimension, integration, snapshots)
                default = (f" (its default: the particles of {physics} in {domain.dimension}D that fit in "
                           f"{MEMORY_BUDGET / 1e9:g} GB)")
            if particles > limit:
                ghosts = f", {layers} ghost layers on every face included" if layers else ""
                problem(("domain", "spacing"),
                        f"the box {list(domain.lower)} - {list(domain.upper)} m needs {particles:.4g} particles"
                        f"{ghosts}, about {particles * per_particle / 1e9:.3g} GB, above domain.max_particles = "
                        f"{limit}{default}: take a larger spacing or a smaller box, or raise domain.max_particles")

    times = time.output_times if time is not None else ()
    times_ok = (time is not None and bool(times) and time.end_time > time.time_step
                and all(0.0 <= value <= time.end_time for value in times)
                and all(later - earlier >= time.time_step * (1.0 - 1e-9) for earlier, later in pairwise(times)))
    steps_ok = False
    if time is not None and time.end_time > time.time_step:
        limit = time.step_limit
        if physics is not None and is_adaptive(physics, time.integration):
            largest_step = time.max_time_step or 100.0 * time.time_step
            fewest = time.end_time / largest_step
            if fewest > limit:
                given = ("" if time.max_time_step is not None
                         else f" (its default, 100 time_step = {largest_step:.6g} s)")
                problem(("time", "max_time_step"),
                        f"the implicit run takes at least end_time / max_time_step{given} = {fewest:.4g} steps, "
                        f"above time.max_steps = {limit}: take a larger max_time_step or raise time.max_steps")
        else:
            steps = time.end_time / time.time_step
            steps_ok = steps <= limit
            if not steps_ok:
                problem(("time", "time_step"),
                        f"the run to time.end_time = {time.end_time:.10g} s takes end_time / time_step = {steps:.4g} "
                        f"steps, above time.max_steps = {limit}: take a larger time_step or a shorter end_time, or "
                        "raise time.max_steps")

    if times_ok:
        last = times[-1]
        if last < time.end_time and not math.isclose(last, time.end_time, rel_tol=1e-9):
            problem(("time", "end_time"), f"the last of time.output_times is {last:.10g} s, where the run stops; "
                                          f"set end_time to {last:.10g} s or add it to output_times")
        if steps_ok:  # a fixed-step mode: no two output times may fall on one whole step
            stored = whole_steps(times, time.time_step)
            for index in range(1, stored.size):
                if stored[index] <= stored[index - 1]:
                    problem(("time", "output_times", index),
                            f"is stored at step {stored[index]}, the step of time.output_times[{index - 1}] "
                            f"(the nearest whole step of time.time_step = {time.time_step:.6g} s): move it "
                            "by half a step")

    advection = sections.get("advection")
    if advection is not None and domain is not None and axes_ok:
        diagonal = math.sqrt(sum((high - low) ** 2 for low, high in zip(domain.lower, domain.upper)))
        if advection.width > 1000.0 * diagonal:
            problem(("advection", "width"), f"must be at most 1000 box diagonals, {1000.0 * diagonal:.6g} m: wider, "
                                            "the profile is uniform across the box to 5e-7")
        if advection.width < 0.5 * domain.spacing:
            problem(("advection", "width"), f"must be at least half a spacing, {0.5 * domain.spacing:.6g} m: a "
                                            "narrower profile is a spike on at most one particle (gaussian) or may "
                                            "hold no particle (top_hat)")

    shear = sections.get("shear")
    if shear is not None and time is not None:
        strain = shear.shear_rate * time.time_step
        if strain > SHEAR_STRAIN_STEP_LIMIT:
            problem(("shear", "shear_rate"),
                    f"shears {strain:.3g} per step of time.time_step = {time.time_step:.6g} s, above "
                    f"{SHEAR_STRAIN_STEP_LIMIT:g} (a soil yields at strains of about 1e-3): take a smaller "
                    "shear_rate or time_step")

    seepage = sections.get("seepage")
    consolidation = sections.get("consolidation")
    if consolidation is not None and seepage is not None and consolidation.load > 0.0:
        nu = consolidation.poisson_ratio
        constrained = consolidation.young_modulus * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
        strain = consolidation.load / constrained
        if strain >= seepage.porosity:
            problem(("consolidation", "load"),
                    f"compresses the skeleton elastically by load / M = {strain:.3g} (M = E (1 - nu) / ((1 + nu) "
                    f"(1 - 2 nu)) = {constrained:.4g} Pa, the constrained modulus), at least the porosity "
                    f"{seepage.porosity:g}: the pores would close")
    if seepage is not None and domain is not None and axes_ok:
        heads = [condition.head for condition in seepage.boundaries.values() if condition.type == "head"]
        if consolidation is not None:
            heads += [condition.head for condition in consolidation.drained_boundaries.values()
                      if condition.type == "head"]
        if seepage.initial_profile is not None:
            heads += list(seepage.initial_profile.head)
        elif seepage.initial_water_table is not None:
            heads.append(seepage.initial_water_table - domain.upper[-1])
        if heads:
            suction = max(0.0, -min(heads))
            relative = _relative_conductivity(seepage, suction)
            if not relative >= RELATIVE_CONDUCTIVITY_MINIMUM:
                law = ("k_sat exp(-g_a s)" if seepage.conductivity == "gardner"
                       else "Mualem's k_sat S_e^g_l [1 - (1 - S_e^(1/m))^m]^2")
                problem(("seepage", "shape_a"),
                        f"at the largest suction of the initial state and the boundaries, s = {suction:.6g} m, the "
                        f"conductivity {law} is {relative:.3g} k_sat, below {RELATIVE_CONDUCTIVITY_MINIMUM:g} k_sat "
                        "(zero in float64; the stable step of Eq. 84 divides by it): take a smaller shape_a")
            lowest = min(heads)
            content = 1.0 + seepage.fluid_density * seepage.gravity * lowest / seepage.fluid_bulk_modulus
            if not content > 0.0:
                problem(("seepage", "fluid_bulk_modulus"),
                        f"with the lowest initial or boundary head, {lowest:.6g} m, the pore water's content "
                        f"1 + gamma_f h / K_f (Eq. 23 linearised) is {content:.3g}, not positive: the fluid is "
                        "too soft for that suction")


def _relative_conductivity(seepage, suction):
    """k / k_sat (-) at ``suction`` s = -h >= 0 (m) by the case's functions (Eqs. 47, 48, 93; the formulas of
    sph.models.hydraulics): Gardner's exp(-g_a s), or Mualem's on van Genuchten's or Gardner's effective saturation.
    0 where it underflows, nan where it does not evaluate."""
    if suction <= 0.0:
        return 1.0
    with np.errstate(all="ignore"):
        if seepage.conductivity == "gardner":
            return float(np.exp(-seepage.shape_a * suction))
        if seepage.retention == "gardner":
            effective = np.exp(-seepage.shape_a * suction)
        else:
            exponent = (1.0 - seepage.shape_n) / seepage.shape_n
            effective = (1.0 + np.float64(seepage.shape_a * suction) ** seepage.shape_n) ** exponent
        if not effective > 0.0:
            return 0.0
        shape_m = (seepage.shape_n - 1.0) / seepage.shape_n
        inner = 1.0 - (1.0 - effective ** (1.0 / shape_m)) ** shape_m
        return float(effective ** seepage.mualem_exponent * inner * inner)


def _length_reason(count, dimension):
    """Reason for a list with the wrong number of entries."""
    entries = "entry" if dimension == 1 else "entries"
    return f"expected {dimension} {entries} (domain.dimension = {dimension}), got {count}"
