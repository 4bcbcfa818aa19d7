"""The closed-loop world, built on highway-env's road network, lanes and kinematics.

Nothing outside this package touches highway-env types. See docs/coordinates.md for frames.
"""
