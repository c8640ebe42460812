"""Simulation: one implementation of the forces and the manoeuvre logic (`kernel`, compiled by numba
when present), ship parameters packed by name (`params`), the force models (`models`: MMG
reference, fitted set), manoeuvres and the simulated track (`simulate`), predictions (`predict`)."""
from .models import COMPONENTS, FittedModel, HarmonicForce, MMGModel, trim_rps
from .predict import predict, replay, replay_schedule
from .simulate import (
                       MANOEUVRES,
                       Acceleration,
                       Schedule,
                       SimResult,
                       TurningCircle,
                       ZigZag,
                       default_dt,
                       model_columns,
                       simulate,
                       standard_manoeuvre,
)

__all__ = ["MMGModel", "FittedModel", "HarmonicForce", "COMPONENTS", "trim_rps", "predict", "replay", "replay_schedule",
           "MANOEUVRES", "standard_manoeuvre", "Acceleration", "Schedule", "SimResult", "TurningCircle", "ZigZag",
           "default_dt", "model_columns", "simulate"]
