"""Simulation: MMG forces, fitted models, the integrator and the manoeuvre controllers."""
from .mmg import MMGModel, trim_rps
from .model import FittedModel, predict, replay_schedule
from .simulate import Acceleration, Schedule, SimResult, TurningCircle, ZigZag, default_dt, model_columns, simulate

__all__ = ["MMGModel", "trim_rps", "FittedModel", "predict", "replay_schedule", "Acceleration", "Schedule",
           "SimResult", "TurningCircle", "ZigZag", "default_dt", "model_columns", "simulate"]
