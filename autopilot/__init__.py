"""hexsitl's flight stack: clock, parameters, estimator, commander, missions, control, MAVLink."""

__version__ = "0.1.0"
