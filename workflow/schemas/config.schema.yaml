$schema: "https://json-schema.org/draft/2020-12/schema"
title: granuflow study configuration
description: >
  One study = one drum set-up swept over fill level and liquid content. SI units
  throughout (m, kg, s, N, Pa); fractions are fractions (0.12, not 12).
  Every key has a `unit` and bounds; unknown keys are errors. Keys with a
  `default` may be left out.
type: object
additionalProperties: false
required: [drum, particles, material, liquid, sweep]
properties:
  seed:
    description: Seed for every random choice (insertion positions, Leiden, sieve shaking).
    type: integer
    minimum: 1
    maximum: 2147483647
    default: 12345
    unit: "-"
  name:
    description: Study name, used in reports.
    type: string
    default: study
    unit: "-"

  drum:
    description: Rotating drum, simulated as a thin periodic slice (axis z, gravity -y).
    type: object
    additionalProperties: false
    required: [diameter, thickness, rpm, revolutions]
    properties:
      diameter: {description: Inner drum diameter D., type: number, minimum: 0.005, maximum: 2.0, unit: m}
      thickness: {description: "Slice depth T along the axis (periodic in z).", type: number, minimum: 0.001, maximum: 0.5, unit: m}
      rpm: {description: Rotation speed N (counter-clockwise about +z)., type: number, exclusiveMinimum: 0, maximum: 300, unit: rev/min}
      revolutions: {description: Drum revolutions in the granulate scene., type: number, exclusiveMinimum: 0, maximum: 1000, unit: "-"}
      chord_tolerance:
        description: Largest gap between the true circle and a wall facet (sets the facet count).
        type: number
        exclusiveMinimum: 0
        maximum: 0.01
        default: 5.0e-5
        unit: m
      rotation:
        description: >
          How the wall turns. `surface_velocity`: static mesh with a tangential surface
          velocity (measured 13 % faster, same bed response); `moving_mesh`: the mesh rotates.
        enum: [surface_velocity, moving_mesh]
        default: surface_velocity
        unit: "-"
      wall_friction:
        description: >
          Sliding friction of particle-wall contacts in the granulate scene; unset: material.friction
          (Table 3 gives one value for every contact). A stated deviation, for testing what makes the
          bed tumble (docs/study/bed_motion.md). The fill keeps the material's, so a variant reuses the fills.
        type: number
        minimum: 0
        maximum: 2
        unit: "-"
      wall_rolling_friction:
        description: >
          Rolling friction (model cdt) of particle-wall contacts in the granulate scene; unset:
          material.rolling_friction. A stated deviation, as drum.wall_friction.
        type: number
        minimum: 0
        maximum: 1
        unit: "-"
      lifters:
        description: >
          Number of rectangular lifter bars on the wall, evenly spaced; unset: a smooth wall (the
          study's). Needs drum.lifter_height, drum.lifter_width and drum.rotation moving_mesh (bars must
          turn with the wall). A stated deviation, for testing what makes the bed tumble; the fill has them too.
        type: integer
        minimum: 2
        maximum: 64
        unit: "-"
      lifter_height:
        description: Height of a lifter bar, from its base corners on the wall (with drum.lifters).
        type: number
        exclusiveMinimum: 0
        maximum: 0.5
        unit: m
      lifter_width:
        description: Width of a lifter bar across the wall (with drum.lifters).
        type: number
        exclusiveMinimum: 0
        maximum: 0.5
        unit: m

  particles:
    description: Bidisperse bed of fines and seeds.
    type: object
    additionalProperties: false
    required: [fines, seeds]
    properties:
      fines: {$ref: "#/$defs/species"}
      seeds: {$ref: "#/$defs/species"}
      seed_mass_fraction:
        description: "Assumption (the study leaves it open): seed share of the bed's solid mass."
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.5
        unit: "-"
      bulk_packing_fraction:
        description: >
          Assumption: solid volume fraction of the settled bed, used to turn the fill
          level f (bed volume / drum volume) into particle counts.
        type: number
        minimum: 0.3
        maximum: 0.74
        default: 0.6
        unit: "-"

  material:
    description: Hertz-Mindlin contact properties (Table 3), shared by particles and wall.
    type: object
    additionalProperties: false
    required: [youngs_modulus, poisson_ratio, friction, rolling_friction, restitution]
    properties:
      youngs_modulus: {description: Young's modulus Y., type: number, minimum: 1.0e4, maximum: 1.0e12, unit: Pa}
      poisson_ratio: {description: Poisson's ratio nu., type: number, exclusiveMinimum: 0, maximum: 0.5, unit: "-"}
      friction: {description: Static (sliding) friction coefficient., type: number, minimum: 0, maximum: 2, unit: "-"}
      rolling_friction: {description: Rolling friction coefficient (model cdt)., type: number, minimum: 0, maximum: 1, unit: "-"}
      restitution: {description: Coefficient of restitution e., type: number, minimum: 0.01, maximum: 1, unit: "-"}

  liquid:
    description: Liquid bridges, LIGGGHTS `cohesion washino/capillary/viscous` (Rabinovich + Nase).
    type: object
    additionalProperties: false
    required: [surface_tension, viscosity, contact_angle]
    properties:
      surface_tension: {description: Liquid-vapour surface tension., type: number, minimum: 0, maximum: 1, unit: N/m}
      viscosity: {description: Binder viscosity., type: number, minimum: 0, maximum: 100, unit: Pa s}
      contact_angle: {description: Contact angle theta., type: number, minimum: 0, maximum: 90, unit: deg}
      bridge_volume_fraction:
        description: "Share of the two particles' liquid that forms a bridge (LIGGGHTS lbVolumeFraction)."
        type: number
        exclusiveMinimum: 0
        maximum: 0.5
        default: 0.05
        unit: "-"
      min_separation_ratio:
        description: >
          Assumption: LIGGGHTS minSeparationDistanceRatio, a ratio to rEff that caps the
          lubrication singularity (0.01-0.05 gives Nase behaviour; the docs' 1.01 makes it a constant drag).
        type: number
        exclusiveMinimum: 0
        maximum: 1
        default: 0.02
        unit: "-"
      max_separation_ratio:
        description: >
          Assumption: LIGGGHTS maxSeparationDistanceRatio; pairs farther apart than
          (ratio - 1)(ri + rj) see no bridge. 1.1 lets it govern ~98 % of bridges; ~1.5 lets
          Lian's rupture distance govern at 1.6x run time.
        type: number
        exclusiveMinimum: 1
        maximum: 3
        default: 1.1
        unit: "-"

  simulation:
    description: Integration and output settings.
    type: object
    additionalProperties: false
    default: {}
    properties:
      timestep: {description: DEM timestep., type: number, exclusiveMinimum: 0, maximum: 1.0e-3, default: 5.0e-6, unit: s}
      max_rayleigh_fraction:
        description: >
          The timestep must not exceed this fraction of the fines' Rayleigh time. Measured
          (`granuflow bench timestep`, README): 0.16 T_R is as accurate as 0.05 T_R, 0.3 T_R doubles
          the bridge count, 0.5 T_R blows up.
        type: number
        exclusiveMinimum: 0
        maximum: 0.5
        default: 0.2
        unit: "-"
      max_hertz_fraction:
        description: LIGGGHTS stops the run when the timestep exceeds this fraction of the Hertz contact time at the speeds it sees (fix check/timestep/gran).
        type: number
        exclusiveMinimum: 0
        maximum: 0.5
        default: 0.1
        unit: "-"
      skin: {description: Neighbour-list skin (0.25 mm measured fastest)., type: number, exclusiveMinimum: 0, maximum: 0.01, default: 2.5e-4, unit: m}
      thermo_interval: {description: Steps between log lines (progress and stability checks)., type: integer, minimum: 10, maximum: 10000000, default: 1000, unit: steps}
      restart_interval: {description: Steps between restart files (resume after a kill)., type: integer, minimum: 100, maximum: 100000000, default: 100000, unit: steps}
      dump_interval:
        description: Steps between atom dumps during granulation (0 = only the start and end states).
        type: integer
        minimum: 0
        maximum: 100000000
        default: 0
        unit: steps
      insertion_packing:
        description: Solid fraction of the loose bed the fill scene inserts before settling.
        type: number
        minimum: 0.05
        maximum: 0.35
        default: 0.25
        unit: "-"
      settle_time:
        description: Longest time the fill scene lets the bed settle.
        type: number
        exclusiveMinimum: 0
        maximum: 100
        default: 1.0
        unit: s
      settle_speed:
        description: The fill scene stops early once the particles' rms speed is below this.
        type: number
        exclusiveMinimum: 0
        maximum: 1
        default: 0.005
        unit: m/s

  sweep:
    description: The study's parameter grid; every fill level is run with every liquid content.
    type: object
    additionalProperties: false
    required: [fill_levels, liquid_contents]
    properties:
      fill_levels:
        description: Fill level f = settled bed volume / drum volume.
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, minimum: 0.005, maximum: 0.4, unit: "-"}
        unit: "-"
      liquid_contents:
        description: Liquid content L on the seeds only, as volume fraction of the seed volume.
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, maximum: 1, unit: "-"}
        unit: "-"
      replicates:
        description: >
          Runs per sweep point, each from its own insertion (replicate 0 the config's seed, k > 0 seeds
          derived from it and k; folders f<f>_L<L>_r<k>): the run-to-run scatter every GSD is set against.
        type: integer
        minimum: 1
        maximum: 20
        default: 1
        unit: "-"

  sieve:
    description: >
      DEM sieving (scene `sieve`): the granulated state placed on a stack of square-mesh
      sieve plates (periodic x,y; vertical z) and shaken along x, y and z in phase.
    type: object
    additionalProperties: false
    default: {}
    properties:
      apertures:
        description: "Square apertures, largest first (the study: 8 mm to 1 mm in sqrt(2) steps, then 0.5 mm; a pan is always added)."
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, minimum: 1.0e-4, maximum: 0.1, unit: m}
        default: [8.0e-3, 5.656854249492381e-3, 4.0e-3, 2.8284271247461903e-3, 2.0e-3, 1.4142135623730951e-3, 1.0e-3, 5.0e-4]
        unit: m
      spacing: {description: "Vertical distance between plates (half-height 200 mm test sieves).", type: number, minimum: 0.005, maximum: 0.2, default: 0.0254, unit: m}
      wire_tolerance:
        description: Largest relative deviation of a plate's wire width from the ISO 3310-1 nominal value, after fitting a whole number of pitches into the cell.
        type: number
        minimum: 0
        maximum: 2
        default: 0.4
        unit: "-"
      froude: {description: "Sieving Froude number Fr_s = A omega^2 / g (per axis).", type: number, exclusiveMinimum: 0, maximum: 20, default: 1.5, unit: "-"}
      amplitude: {description: "Shaking amplitude A along each of x, y, z; the frequency follows from froude.", type: number, exclusiveMinimum: 0, maximum: 0.02, default: 1.0e-3, unit: m}
      shaking:
        description: >
          `moving_mesh`: every plate wiggles (reference); `inertial_force`: static stack, the
          frame's inertial force on the particles (exact for a rigid translating stack). At study
          scale (two beds) the modes differ by 0.2x the insertion scatter and the static stack is
          ~1.1x faster; in the smoke state it is 1.65x faster but the mean KS between modes
          (0.123) exceeds the seed-to-seed KS (0.109). The default is the reference, with which
          the archived sieves were made; see docs/sieving.md.
        enum: [moving_mesh, inertial_force]
        default: moving_mesh
        unit: "-"
      skip_unreachable:
        description: Leave out the sieves above the largest bridge-bound cluster's passing size (one guard sieve above it is kept).
        type: boolean
        default: true
        unit: "-"
      level_margin: {description: "Level i counts what lies from this far below sieve i's plane up to this far below the next plane.", type: number, minimum: 0.001, maximum: 0.05, default: 5.0e-3, unit: m}
      placement_gap: {description: Gap between the bed's lowest particle and the top sieve when it is placed., type: number, minimum: 0, maximum: 0.01, default: 2.0e-4, unit: m}
      x_clearance: {description: Free x length between the bed and its periodic image., type: number, minimum: 0, maximum: 0.1, default: 2.0e-3, unit: m}
      random_offset: {description: "Place the bed at a random x,y offset in the periodic cell (from `seed`); false = centred.", type: boolean, default: true, unit: "-"}
      check_interval: {description: Time between level-mass checks., type: number, exclusiveMinimum: 0, maximum: 10, default: 0.02, unit: s}
      steady_mass_fraction: {description: "Steady when at most this fraction of the total mass changed level per check ...", type: number, minimum: 0, maximum: 0.5, default: 1.0e-3, unit: "-"}
      steady_checks: {description: "... for this many checks in a row ...", type: integer, minimum: 1, maximum: 1000, default: 3, unit: "-"}
      min_time: {description: "... and after at least this much shaking.", type: number, minimum: 0, maximum: 100, default: 0.1, unit: s}
      time_limit: {description: Longest shaking time (the run ends there if never steady)., type: number, exclusiveMinimum: 0, maximum: 1000, default: 2.0, unit: s}
      dump_interval: {description: Steps between snapshot dumps (0 = final state only)., type: integer, minimum: 0, maximum: 100000000, default: 0, unit: steps}

  analysis:
    description: Granule detection on the granulated state (and on the wetted, unrotated control).
    type: object
    additionalProperties: false
    default: {}
    properties:
      frames:
        description: >
          States to analyse: `final` (after rotation) and `start` (seeds just wetted, drum not yet
          turned; the control that shows what the network methods find without granulation).
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [start, final]}
        default: [final, start]
        unit: "-"
      component_zetas:
        description: "Component detection: fractions zeta of the weakest bridges dropped."
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, minimum: 0, exclusiveMaximum: 1}
        default: [0.6]
        unit: "-"
      leiden_resolutions:
        description: "Community detection: Leiden modularity resolutions gamma."
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, maximum: 100}
        default: [0.5, 1.0, 1.5]
        unit: "-"
      cpm_resolutions:
        description: "Community detection with the resolution-limit-free constant Potts model (Leiden, method `cpm`): bridge weight per particle pair in units of two fines' contact capillary force. 0.01: size-independent GSD (docs/bench/size_independence.md); [] to skip."
        type: array
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, maximum: 100}
        default: [0.01]
        unit: "-"
      leiden_seeds:
        description: Leiden runs with consecutive seeds (from `seed`); more than one gives a consensus and the seed-to-seed NMI.
        type: integer
        minimum: 1
        maximum: 100
        default: 3
        unit: "-"
      leiden_backend:
        description: "igraph's built-in Leiden (8x faster at the same modularity) or leidenalg."
        enum: [igraph, leidenalg]
        default: igraph
        unit: "-"
      leiden_iterations:
        description: >
          Leiden iterations: `auto` = 2, or 1 for graphs of more than 1e6 bridges (there the second
          iteration costs ~2 s and moved the GSD less than a change of seed; `granuflow bench leiden`,
          README); -1 = until stable.
        anyOf:
          - {enum: [auto]}
          - {type: integer, minimum: 1}
          - {const: -1}
        allowed: "auto \\| -1 \\| >= 1"
        default: auto
        unit: "-"
      edge_weight:
        description: >
          Edge weight of the bridge graph for component and Leiden detection: `bridge` =
          |F_cap + F_visc| (the study's), `pair` = |F| of the pair dump (contact + bridge), `capillary`
          = |F_cap|, `unit` = 1 per bridge. On beds of known granules (`granuflow bench planted`,
          docs/bench/planted.md) `bridge` and `capillary` scored alike and `pair` worse.
        enum: [bridge, pair, capillary, unit]
        default: bridge
        unit: "-"

  engine:
    description: How LIGGGHTS is launched.
    type: object
    additionalProperties: false
    default: {}
    properties:
      np: {description: MPI ranks per engine run., type: integer, minimum: 1, maximum: 4096, default: 1, unit: "-"}
      launcher: {description: "mpirun locally, srun inside SLURM.", enum: [mpirun, srun, none], default: mpirun, unit: "-"}

  settle:
    description: >
      Liquid settling (scene `settle`, backend `cfdem`): the granulated state placed just below the
      surface of a still-water column and left to settle, written as a CFDEM case (cfdemSolverPiso +
      LIGGGHTS) for a machine that has CFDEM. The column is vertical along y (gravity -y, as in the
      drum), walled at the bottom, open at the water surface, periodic along x and z; see
      docs/settling-cfdem.md.
    type: object
    additionalProperties: false
    default: {}
    properties:
      height: {description: "Water column height H: the CFD mesh and the DEM box span y = 0 (bottom wall) to H (water surface).", type: number, minimum: 0.01, maximum: 5, default: 0.3, unit: m}
      width: {description: "Column width along x (periodic); must hold the bed's x extent plus clearance.", type: number, minimum: 0.005, maximum: 2, default: 0.12, unit: m}
      depth: {description: "Column depth along z, the drum axis (periodic); rounded up to a whole number of drum slabs, which are tiled along z.", type: number, minimum: 0.001, maximum: 2, default: 0.02, unit: m}
      clearance: {description: Free x length between the bed and its periodic image., type: number, minimum: 0, maximum: 0.1, default: 2.0e-3, unit: m}
      placement_gap: {description: Gap between the top of the placed bed and the water surface., type: number, minimum: 0, maximum: 0.1, default: 1.0e-3, unit: m}
      water_density: {description: "Water density (the CFD field rho that drag and Archimedes read); 20 degC water.", type: number, minimum: 500, maximum: 2000, default: 998.2, unit: kg/m^3}
      water_viscosity: {description: "Dynamic viscosity of the water (20 degC); the case's kinematic nu = mu / rho.", type: number, exclusiveMinimum: 0, maximum: 10, default: 1.002e-3, unit: Pa s}
      drag_model:
        description: >
          CFDEM drag force model. DiFeliceDrag (the settlingTestMPI tutorial's) uses the Dallavalle
          Cd = (0.63 + 4.8/sqrt(Re))^2: in clear water 0.0804 m/s for a 0.5 mm fine vs 0.0864 m/s with
          SchillerNaumannDrag, a result-changing choice.
        enum: [DiFeliceDrag, SchillerNaumannDrag, KochHillDrag, GidaspowDrag]
        default: DiFeliceDrag
        unit: "-"
      model_type:
        description: "Volume-averaged Navier-Stokes form (Zhou et al. 2010). B (the tutorial's) takes drag + Archimedes; A and Bfull add gradPForce and viscForce, which CFDEM requires for them."
        enum: [A, B, Bfull]
        default: B
        unit: "-"
      coupling_interval: {description: "DEM steps per CFD-DEM data exchange (CFDEM couplingInterval = LIGGGHTS couple_every); the coupling time is this x simulation.timestep.", type: integer, minimum: 1, maximum: 100000, default: 100, unit: steps}
      cell_size: {description: "Requested CFD cell edge; each axis gets the largest whole number of cells not smaller than it. The `divided` void fraction needs >= 3 largest particle diameters.", type: number, minimum: 1.0e-4, maximum: 0.5, default: 6.0e-3, unit: m}
      fluid_cell_size: {description: "Embedded backend (liggghts) only: fluid cell edge in x and y (one cell across the slab). Each particle is averaged over its own kernel (settle.kernel_width), so cells may be smaller than particles; 1 mm lets the fluid inside a 3.5 mm granule move with it (docs/settling.md).", type: number, minimum: 2.5e-4, maximum: 0.5, default: 1.0e-3, unit: m}
      kernel_width: {description: "Embedded backend (liggghts) only: half-width of each particle's tent kernel (void fraction, drag exchange, fluid velocity) in its own diameters, at least one cell. 3 keeps a lone seed's own void fraction >= 0.99 (terminal speed within 1.3 %); 2 lowers it 3 %.", type: number, minimum: 1.0, maximum: 20, default: 3.0, unit: particle diameters}
      cfd_timestep: {description: "CFD deltaT (fixed: CFDEM forbids an adjustable one); must divide the coupling time exactly and not exceed it.", type: number, exclusiveMinimum: 0, maximum: 0.1, default: 5.0e-4, unit: s}
      ranks: {description: "MPI ranks of the coupled run (= numberOfSubdomains = DEM processors, all split along x).", type: integer, minimum: 1, maximum: 4096, default: 1, unit: "-"}
      end_time: {description: "Settling time simulated (rounded up to a whole number of dump intervals).", type: number, exclusiveMinimum: 0, maximum: 100, default: 1.5, unit: s}
      dump_interval: {description: "Time between atom + pair dumps (the settling GSD frames) and CFD field writes; rounded to a whole number of coupling times.", type: number, exclusiveMinimum: 0, maximum: 100, default: 0.05, unit: s}

$defs:
  species:
    type: object
    additionalProperties: false
    required: [diameter, density]
    properties:
      diameter: {description: Sphere diameter., type: number, minimum: 1.0e-5, maximum: 0.05, unit: m}
      density: {description: Solid density., type: number, minimum: 100, maximum: 25000, unit: kg/m^3}
