"""Kinematics from tracks: Richardson differentiation, filters and resampling (`differentiate`),
the Kalman/RTS smoother for measured, noisy tracks (`smoothing`, imported on use: it needs scipy)."""
from .differentiate import (
                            MIN_SAMPLES,
                            FilterSpec,
                            apply_filter,
                            body_kinematics,
                            moving_average,
                            order_estimate,
                            parse_filter,
                            resample_uniform,
                            richardson_first,
                            richardson_second,
                            savgol,
                            track_kinematics,
)

__all__ = ["MIN_SAMPLES", "FilterSpec", "apply_filter", "body_kinematics", "moving_average", "order_estimate",
           "parse_filter", "resample_uniform", "richardson_first", "richardson_second", "savgol", "track_kinematics"]
