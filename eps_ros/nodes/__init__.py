"""The ROS layer: the ``eps_simulator`` and ``eps_monitor`` nodes and what they share.

Only this package imports rclpy.  ``simulator`` and ``monitor`` are the two
nodes (console scripts ``simulator`` and ``monitor``); ``graph`` holds what
both use on the graph (QoS, the guarded publish, status names, the mirror's
lifecycle); ``parameters`` declares the policy's tables as ROS parameters;
``messages`` turns engine state into messages; ``runner`` starts, spins and
stops a node process.
"""
