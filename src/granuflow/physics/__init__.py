"""Contact and liquid-bridge formulas, vectorised, exactly as LIGGGHTS 3.8.0 computes them.

Every function takes SI values (m, kg, s, N, Pa) and numpy arrays or scalars,
and broadcasts. Liquid content L is a volume fraction of the particle volume
(0.12 = 12 %), the convention LIGGGHTS's ``surfaceLiquidContent`` really uses.

Sources
-------
- Rayleigh time: Thornton & Randall (1988); the form used by LIGGGHTS's
  ``fix check/timestep/gran``.
- Hertz-Mindlin: Eqs. 8-9 of the study (Norouzi et al. 2016, *Coupled CFD-DEM
  modeling*), LIGGGHTS ``normal_model_hertz``.
- Capillary force: Rabinovich et al., Langmuir 21 (2005) 10992, Eqs. 19, 20,
  A3 (separated) and A11 (touching), as coded in LIGGGHTS
  ``cohesion_model_washino_capillary_viscous.h``.
- Viscous force: Nase et al., Powder Technol. 116 (2001) 214, via Shi &
  McCarthy, Powder Technol. 184 (2008) Eqs. 40-41, same LIGGGHTS file.
- Rupture distance: Lian, Thornton & Adams, J. Colloid Interface Sci. 161
  (1993) 138, capped by LIGGGHTS's neighbour cutoff ``maxSeparationDistanceRatio``.

Modules: ``contact`` (Hertz-Mindlin, Rayleigh time), ``bridge`` (capillary, viscous,
rupture, the bridge model's parameters), ``kinematics`` (gravity, Froude numbers).
"""

from granuflow.physics.bridge import *  # noqa: F401,F403
from granuflow.physics.contact import *  # noqa: F401,F403
from granuflow.physics.drag import *  # noqa: F401,F403
from granuflow.physics.kinematics import *  # noqa: F401,F403
