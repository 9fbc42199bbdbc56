"""granuflow: LIGGGHTS/CFDEM workflow for DEM studies of wet drum granulation."""

__version__ = "0.1.0"
