"""eps_ros: Euler-Poincare-Suslov nonholonomic systems, their steady motions, live on ROS 2."""
