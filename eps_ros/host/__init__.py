"""What the nodes run on, without ROS: the running system and the rules around it.

``simulation_host`` (:class:`SimulationHost`: the running Simulation, its
pending switch or search, revisions, pacing), ``parameter_policy`` (every
parameter and what a change does), ``pacing`` (real-time schedule),
``repeated_log`` (a cause logged once per interval), ``stamps`` (sim time as
integer stamps), ``thread_pools`` (BLAS pools for one trajectory).  Tested in
process, in milliseconds; the nodes in ``eps_ros.nodes`` only map ROS onto it.
"""
