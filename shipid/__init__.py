"""shipid: hydrodynamic coefficients of a ship's manoeuvring model from its tracks."""
__version__ = "0.1.0"
