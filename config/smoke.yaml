# Tiny smoke case: a 30 mm drum, coarser fines and a faster, shorter rotation, so that
# fill + granulate run in seconds on one core. Same model and same code path as the study.
name: smoke
seed: 7

drum:
  diameter: 0.030
  thickness: 0.005
  rpm: 60
  revolutions: 0.1
  chord_tolerance: 1.0e-4

particles:
  fines: {diameter: 1.0e-3, density: 2900}
  seeds: {diameter: 2.0e-3, density: 2900}
  seed_mass_fraction: 0.5
  bulk_packing_fraction: 0.6

material:
  youngs_modulus: 5.7e6
  poisson_ratio: 0.3
  friction: 0.5
  rolling_friction: 0.02
  restitution: 0.2

liquid:
  surface_tension: 0.073
  viscosity: 1.0e-3
  contact_angle: 0
  min_separation_ratio: 0.02
  max_separation_ratio: 1.1

simulation:
  timestep: 1.0e-5
  thermo_interval: 200
  restart_interval: 2000
  settle_time: 0.15
  settle_speed: 0.01

sweep:
  fill_levels: [0.1]
  liquid_contents: [0.12, 0.30]

sieve:                         # tiny stack: the smoke bed's fines are 1 mm, seeds 2 mm
  apertures: [4.0e-3, 2.8284271247461903e-3, 2.0e-3, 1.4142135623730951e-3]
  time_limit: 0.4
  min_time: 0.1

engine:
  np: 1
  launcher: mpirun

analysis:
  frames: [final, start]
  component_zetas: [0.6]
  leiden_resolutions: [1.0]
  leiden_seeds: 2

settle:                        # CFDEM case (checked offline): a small column for the 30 mm drum's bed (18 mm wide)
  height: 0.08                 # m of water
  width: 0.03                  # m, periodic x: 5 cells of 6 mm
  depth: 0.012                 # m, periodic z: 3 drum slabs of 5 mm = 2 cells
  cfd_timestep: 1.0e-3         # s = the coupling time 100 x 1e-5 s (no CFD sub-steps)
  end_time: 0.2                # s
  dump_interval: 0.02          # s
