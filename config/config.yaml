# granuflow study: wet drum granulation (the study's Table 3). SI units; fractions as fractions.
# Every key, its unit and its allowed range: workflow/schemas/config.schema.yaml and README.md.
name: drum-granulation
seed: 20261213                 # every random choice derives from this

drum:
  diameter: 0.100              # m, D
  thickness: 0.005             # m, T: periodic slice along the drum axis
  rpm: 36                      # rev/min, N (Fr = D w^2 / 2g = 0.07)
  revolutions: 10              # granulation length
  chord_tolerance: 5.0e-5      # m, largest circle-to-facet gap of the wall mesh
  rotation: surface_velocity   # static mesh + surface velocity (13 % faster than moving_mesh)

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
  max_rayleigh_fraction: 0.3
  skin: 2.5e-4                 # m
  thermo_interval: 2000        # steps
  restart_interval: 200000     # steps (~1 s simulated)
  dump_interval: 0             # steps; 0 = start and end states only
  insertion_packing: 0.25      # loose bed solid fraction at insertion
  settle_time: 1.0             # s, longest settling
  settle_speed: 0.005          # m/s rms, settled below this

sweep:
  fill_levels: [0.04, 0.08, 0.16]
  liquid_contents: [0.12, 0.30]

engine:
  np: 2                        # MPI ranks per run
  launcher: mpirun             # srun inside SLURM
