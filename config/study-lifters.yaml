# The reduced study in a drum with lifters: what the study's claims look like when the bed tumbles.
# config/study-reduced.yaml with ONE DEVIATION from the study (Table 3 and a smooth drum): 8 rectangular
# lifter bars, 5 mm high and 3 mm wide, on the wall (docs/study/bed_motion.md: in the smooth drum the wet bed
# rides on the wall as a solid lump and never tumbles; with these bars it is carried to ~85 deg and falls).
# The bars turn with the mesh (drum.rotation moving_mesh); the fills have them too. Dumps every 0.1 s, to
# follow the bed's motion (granuflow bed-motion RUN). f = 4, 8 and 16 %; two insertions (run first at f = 4 %).
#   bash scripts/sweep.sh config/study-lifters.yaml --cores 2
name: study-lifters
seed: 20261213                 # every random choice derives from this

drum:
  diameter: 0.100              # m, D
  thickness: 0.005             # m, T: periodic slice along the drum axis
  rpm: 36                      # rev/min, N (Fr = D w^2 / 2g = 0.07)
  revolutions: 1               # granulation length; CUT (study: 10), cost in docs/study/convergence.md
  chord_tolerance: 5.0e-5      # m, largest circle-to-facet gap of the wall mesh
  rotation: moving_mesh        # the bars turn with the mesh
  lifters: 8                   # DEVIATION (the study: a smooth drum)
  lifter_height: 5.0e-3        # m, about half the f = 4 % bed depth (9 mm)
  lifter_width: 3.0e-3         # m

particles:
  fines: {diameter: 0.5e-3, density: 2900}   # m, kg/m^3  (d_f)
  seeds: {diameter: 2.0e-3, density: 2900}   # m, kg/m^3  (d_s)
  seed_mass_fraction: 0.5      # ASSUMPTION: seed share of the solid mass (study: not stated)
  bulk_packing_fraction: 0.6   # ASSUMPTION: settled-bed solid fraction, turns f into particle counts

material:                      # Hertz-Mindlin, particles and wall alike
  youngs_modulus: 5.7e6        # Pa
  poisson_ratio: 0.3
  friction: 0.5
  rolling_friction: 0.02       # model cdt
  restitution: 0.2

liquid:                        # cohesion washino/capillary/viscous
  surface_tension: 0.073       # N/m
  viscosity: 1.0e-3            # Pa s
  contact_angle: 0             # deg
  bridge_volume_fraction: 0.05 # ASSUMPTION: LIGGGHTS default share of liquid in a bridge
  min_separation_ratio: 0.02   # ASSUMPTION: lubrication cut-off, ratio to rEff
  max_separation_ratio: 1.1    # ASSUMPTION: bridge cut-off, (ratio-1)(ri+rj)

simulation:
  timestep: 5.0e-6             # s (0.16 of the fines' Rayleigh time 3.09e-5 s)
  max_rayleigh_fraction: 0.2    # measured: 0.3 T_R already doubles the bridge count
  skin: 2.5e-4                 # m
  thermo_interval: 2000        # steps
  restart_interval: 100000     # steps (0.5 s = 0.3 rev): long runs go in pieces
  dump_interval: 20000         # steps (0.1 s): the bed's motion and the GSD over time
  insertion_packing: 0.25      # loose bed solid fraction at insertion
  settle_time: 1.0             # s, longest settling
  settle_speed: 0.005          # m/s rms, settled below this

sweep:
  fill_levels: [0.04, 0.08, 0.16]
  liquid_contents: [0.12, 0.30]
  replicates: 2                # two insertions per point: the scatter in the tumbling bed

sieve:                         # DEM sieving (scene `sieve`), study section "Sieving"
  apertures: [8.0e-3, 5.656854249492381e-3, 4.0e-3, 2.8284271247461903e-3, 2.0e-3, 1.4142135623730951e-3, 1.0e-3, 5.0e-4]  # m, sqrt(2) series + 0.5 mm; pan added
  spacing: 0.0254              # m between plates (half-height 200 mm test sieves)
  wire_tolerance: 0.4          # wire width within 40 % of ISO 3310-1 nominal after fitting whole pitches
  froude: 1.5                  # Fr_s = A omega^2 / g
  amplitude: 1.0e-3            # m per axis (x, y, z in phase); ASSUMPTION: the study gives only Fr_s
  shaking: moving_mesh         # reference; inertial_force: ~1.1x faster at study scale, within the insertion scatter there (2 beds), not on KS in the smoke state (docs/sieving.md)
  skip_unreachable: true       # no sieves above the largest bridge-bound cluster (one guard kept)
  level_margin: 5.0e-3         # m: levels start this far below each plate
  placement_gap: 2.0e-4        # m between the bed's bottom and the top plate
  x_clearance: 2.0e-3          # m between the bed and its periodic x image
  random_offset: true          # bed at a seed-dependent x,y offset in the cell
  check_interval: 0.02         # s between level-mass checks
  steady_mass_fraction: 1.0e-3 # steady: < this fraction of the mass changes level per check ...
  steady_checks: 3             # ... for this many checks in a row ...
  min_time: 0.1                # s ... after at least this much shaking
  time_limit: 2.0              # s, longest shaking
  dump_interval: 0             # steps between snapshots; 0 = final state only

engine:
  np: 1                        # one rank per run: two runs share the 2-core machine
  launcher: mpirun             # srun inside SLURM

settle:                        # liquid settling, CFDEM case (scene `settle --backend cfdem`); docs/settling-cfdem.md
  height: 0.3                  # m of still water; the bed starts just below the surface
  width: 0.12                  # m, periodic x: holds the 0.1 m drum's bed + clearance
  depth: 0.02                  # m, periodic z (drum axis): 4 drum slabs tiled
  water_density: 998.2         # kg/m^3 (20 C)
  water_viscosity: 1.002e-3    # Pa s (20 C)
  drag_model: DiFeliceDrag     # CFDEM's settlingTestMPI choice; SchillerNaumannDrag settles fines ~7 % faster
  model_type: B                # as the tutorial; A / Bfull add gradPForce + viscForce
  coupling_interval: 25        # DEM steps per exchange (1.25e-4 s): at 100 the embedded 1 mm grid's drag number is 2.4 in the f = 4 % bed (limit 1)
  cell_size: 6.0e-3            # m = 3 seed diameters (the `divided` void-fraction limit; CFDEM case)
  fluid_cell_size: 1.0e-3      # m, embedded backend: finer than a granule (docs/settling.md)
  kernel_width: 3.0            # particle diameters each particle is averaged over (embedded backend)
  cfd_timestep: 1.25e-4        # s = the coupling time (no CFD sub-steps)
  ranks: 1                     # MPI ranks of the coupled run (split along x)
  end_time: 1.5                # s
  dump_interval: 0.05          # s between atom + pair dumps (settling GSD frames)
