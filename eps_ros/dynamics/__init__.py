"""The mathematics (numpy/scipy only): Lie algebras, EPS reduction, integrators, steady motions.

Nothing here imports rclpy or rerun.
"""
