"""CFDEM's model names and what each needs, read from CFDEMcoupling-PUBLIC (cfdem-3.8.1, HEAD abedb07).

No OpenFOAM tool knows CFDEM's model names, so a misspelt one passes every offline check and
only fails when cfdemSolverPiso starts: they are listed here. Names are each model's
``TypeName``; ``PROPS`` are the models whose constructor reads ``dict.subDict(<name>Props)``
(a FatalError when it is missing).
"""

from __future__ import annotations

#: couplingProperties key -> the names CFDEM registers for it.
SELECTORS: dict[str, tuple[str, ...]] = {
    "voidFractionModel": ("divided", "centre", "bigParticle", "trilinear", "Gauss", "IB", "noVoidFraction"),
    "locateModel": ("engine", "engineIB", "standard"),
    "meshMotionModel": ("noMeshMotion",),
    "IOModel": ("basicIO", "off", "sophIO", "trackIO"),
    "probeModel": ("off", "particleProbe"),
    "dataExchangeModel": ("twoWayMPI", "twoWayFiles", "oneWayVTK", "noDataExchange"),
    "averagingModel": ("dense", "dilute"),
    "clockModel": ("off", "standardClock"),
    "smoothingModel": ("off", "constDiffSmoothing"),
}
MODEL_TYPES = ("A", "B", "Bfull", "none")
FORCE_MODELS = ("Archimedes", "ArchimedesIB", "DiFeliceDrag", "GidaspowDrag", "KochHillDrag", "LaEuScalarTemp",
                "MeiLift", "SchillerNaumannDrag", "ShirgaonkarIB", "checkCouplingInterval", "fieldStore",
                "fieldTimeAverage", "gradPForce", "noDrag", "particleCellVolume", "particleVolume",
                "scalarGeneralExchange", "virtualMassForce", "viscForce", "volWeightedAverage")
#: The drag laws among them (what settle.drag_model may name). Their implForceDEM switch
#: defaults to true after CFDEM 3.8.0 (false before): always write it.
DRAG_MODELS = ("DiFeliceDrag", "SchillerNaumannDrag", "KochHillDrag", "GidaspowDrag")
MOM_COUPLE_MODELS = ("implicitCouple", "explicitCouple", "off")
LIGGGHTS_COMMAND_MODELS = ("runLiggghts", "writeLiggghts", "execute", "readLiggghtsData", "setDEMGravity")

#: Models whose <name>Props sub-dictionary must exist.
PROPS = frozenset({
    "oneWayVTK", "twoWayFiles", "twoWayMPI", "constDiffSmoothing", "particleProbe", "engine", "engineIB",
    "implicitCouple", "explicitCouple", "divided", "centre", "bigParticle", "trilinear", "Gauss", "IB",
    *FORCE_MODELS,
})
#: Keys a model's <name>Props must hold, when the sub-dictionary exists (read with lookup(), no default).
PROPS_REQUIRED: dict[str, tuple[str, ...]] = {
    "twoWayMPI": ("liggghtsPath",),
    "constDiffSmoothing": ("lowerLimit", "upperLimit", "smoothingLength"),
    "writeLiggghts": ("overwrite",),
}

#: Fields cfdemSolverPiso reads from 0/ (createFields.H + createCFDEMFields.H): name -> dimensions.
SOLVER_FIELDS: dict[str, tuple[int, ...]] = {
    "p": (0, 2, -2, 0, 0, 0, 0),  # kinematic
    "U": (0, 1, -1, 0, 0, 0, 0),
    "voidfraction": (0, 0, 0, 0, 0, 0, 0),
    "Us": (0, 1, -1, 0, 0, 0, 0),
    "Ksl": (1, -3, -1, 0, 0, 0, 0),
    "rho": (1, -3, 0, 0, 0, 0, 0),  # the fluid's density
}
#: Extra fields a selected model reads.
MODEL_FIELDS: dict[str, tuple[str, ...]] = {"constDiffSmoothing": ("sSmoothField", "vSmoothField")}

#: modelType -> force models it requires / forbids (cfdTools/sanityChecks/level0_Solver.H).
REQUIRES = {"A": ("gradPForce", "viscForce"), "Bfull": ("gradPForce", "viscForce"), "B": ()}
FORBIDS = {"B": ("gradPForce", "viscForce")}

#: OpenFOAM types CFDEM's own libraries add (src/eulerian/fvOptionsCFDEM): unknown to Debian's
#: OpenFOAM, so a tool stopping on one of them is a limit of the offline check, not a fault.
OPENFOAM_EXTENSIONS = ("meanSupVelocityForce",)
