"""shipid engine: all computation (numpy/scipy/pandas only).

Data flows one way: files -> Track -> kinematics -> regression -> CoefficientSet -> simulation ->
metrics/figures. SI units and radians everywhere inside; see columns.py for the track columns.
"""
