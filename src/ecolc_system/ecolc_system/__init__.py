"""The node graph as a whole: how it is started, run and compared (rclpy allowed here).

* :mod:`ecolc_system.launch_file` — the graph's one registry, ``launch/ecolc.launch.yaml``;
* :mod:`ecolc_system.launcher` — ``tools/launch``, the venv's stand-in for ``ros2 launch``;
* :mod:`ecolc_system.graph` — several nodes in one process on their own DDS domain;
* :mod:`ecolc_system.domain_lease` — a DDS domain id no other run on this machine holds;
* :mod:`ecolc_system.loopback` — a lockstep graph with its messages handed over in process;
* :mod:`ecolc_system.run_graph` — one scenario through the real node graph, in lockstep;
* :mod:`ecolc_system.demo` — ``make demo``;
* :mod:`ecolc_system.v2v_relay` / :mod:`ecolc_system.impairments` — an impaired V2V channel;
* :mod:`ecolc_system.open_loop` (with :mod:`open_loop_bag`, :mod:`open_loop_node`,
  :mod:`open_loop_params`) — open-loop replay of a recorded run;
* :mod:`ecolc_system.compare` — how far one run's outputs moved from another's.
"""
