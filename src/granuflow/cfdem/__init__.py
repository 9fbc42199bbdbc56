"""CFDEM cases (CFD-DEM with cfdemSolverPiso + LIGGGHTS): offline validation with OpenFOAM's own
tools and LIGGGHTS, for cases that cannot be run here (CFDEM is not installable on this
platform). ``foam``: a strict dictionary reader; ``models``: CFDEM's model names and what each
needs; ``tools``: running OpenFOAM and LIGGGHTS; ``check``: `granuflow check-case`.
"""
