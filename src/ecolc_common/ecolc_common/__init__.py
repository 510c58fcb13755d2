"""What more than one ecolc package shares below the node graph, in three kinds.

rclpy helpers of the nodes (they work on a node or on ROS messages):

- ``node_util``: parameters declared from dataclass defaults and checked at start, the nodes' ``main()`` loop
- ``qos``: the QoS profile of every topic
- ``diagnostics``: the /diagnostics counters and level of a node
- ``input_gate``: a node's bound-source parameter and gate for a subscribed topic
- ``wall_wait``: a message held for at most a wall-clock time (a node waiting for a peer's input)

Message <-> core-type conversions shared by several packages:

- ``ego_conv``: ``ecolc_msgs/EgoState`` -> :class:`ecolc_model.ego.EgoState`
- ``spat_conv``: ``ecolc_msgs/SPaT`` -> :class:`ecolc_model.signal.SpatInfo` intervals
- ``timeconv``: ROS time messages <-> float seconds
- ``command_modes``: the names of the ``ecolc_msgs/AccelCommand`` mode codes (no ROS import)

Pure helpers without ROS, which the rclpy-free cores (estimator, predictor, controller
cycles) and the evaluation import too:

- ``schedule``: periodic work on the grid of ROS time (``is_due``, ``on_grid``)
- ``source_gate``: accept an input only from its bound source; merge arrays by vehicle id
- ``msg_auth``: the per-launch key and the tags of ``/ego/accel_cmd`` and ``/v2v``
- ``cli``: command-line entry points whose user errors read as one line (``UserError``)
- ``param_check``: every parameter of a node checked at start (names, schema ranges,
  params files, ``-p`` values)
- ``checkout``: where the ecolc checkout is (``project_root``)
"""
