# The ecolc node graph: the one list of its nodes, executables, parameter files and
# parameters (ROS 2 YAML launch format).
#
#   native ROS 2 Jazzy:  ros2 launch launch/ecolc.launch.yaml [name:=value ...]
#   project venv:        tools/launch launch/ecolc.launch.yaml [name:=value ...]
#
# The defaults describe the graph `make demo` runs: eco-lc (MPC + modified PW with
# lane-change prediction) on the default scenario, in lockstep, recorded. The same
# file gives the in-process runs (ecolc_system.run_graph: demo, tests, evaluation),
# the open-loop replay, the benchmarks and tools/gen_config.py their node list
# (ecolc_system.launch_file reads it).
#
# Controllers: eco-lc (defaults); eco-nolc: lane_change_model:=false;
# krauss / glosa (SUMO drives the CAV): vehicle_nodes:=false cav_mode:=krauss|glosa.
# Real time instead of lockstep: clock_mode:=realtime (then the wall-clock limits
# below should be the nodes' own, e.g. prediction_wait_s:=0.5 mpc_timeout_s:=0.5
# lockstep_timeout_s:=1.0 ego_wait_s:=0.05 input_wait_s:=0.05).
launch:
  - arg: {name: scenario, default: "", description: "scenario YAML; empty: the shipped scenarios/default.yaml"}
  - arg: {name: run_dir, default: "", description: "run folder; empty: runs/<UTC time>-<scenario>-<cav_mode>"}
  - arg: {name: cav_mode, default: external, description: "external (the ecolc controller drives the CAV) | krauss | glosa"}
  - arg: {name: vehicle_nodes, default: "true", description: "start estimator, predictor and controller (false for krauss / glosa)"}
  - arg: {name: lane_change_model, default: "true", description: "true: eco-lc (modified PW + lane changes); false: eco-nolc (standard PW)"}
  - arg: {name: clock_mode, default: lockstep, description: "lockstep | realtime"}
  - arg: {name: realtime_factor, default: "1.0", description: "clock_mode realtime: simulated seconds per wall second"}
  - arg: {name: record, default: "true", description: "record every topic to <run_dir>/bag"}
  - arg: {name: bag, default: "", description: "bag folder of the recorder; empty: a dated folder in the current directory (tools/launch: <run_dir>/bag)"}
  - arg: {name: horizon_s, default: "10.0", description: "prediction and MPC horizon [s], one value for both (checked at start-up)"}
  - arg: {name: auth_key_file, default: "", description: "per-launch key shared by bridge, controller, estimator, predictor (tools/run ecolc_common keygen FILE); empty: no authentication"}
  - arg: {name: map_stop_line_m, default: "500.0", description: "stop line of the map [m] (the default scenario's signal); .nan: no map"}
  # Wall-clock limits: generous in lockstep, so that a slow machine gives the same
  # result, only later (the nodes' own defaults protect a real vehicle).
  - arg: {name: lockstep_timeout_s, default: "60.0", description: "bridge: wall seconds to wait for a step's answers"}
  - arg: {name: prediction_wait_s, default: "10.0", description: "controller: wall seconds to wait for a step's prediction"}
  - arg: {name: mpc_timeout_s, default: "30.0", description: "controller: wall-time limit of one MPC solve"}
  - arg: {name: input_wait_s, default: "5.0", description: "predictor: wall seconds to hold an estimate for the /ego/state and /v2v of its step (processes: DDS does not order them)"}
  - arg: {name: ego_wait_s, default: "5.0", description: "estimator: wall seconds to hold a /v2v array for the ego state of its step (processes: DDS does not order the two)"}
  - arg: {name: start_delay_s, default: "3.0", description: "bridge: wall seconds before the first step (discovery of the other processes)"}
  - arg: {name: peer_wait_s, default: "60.0", description: "bridge: then at most these wall seconds until the answering nodes are matched"}

  # the recorder first: it subscribes to each topic as it sees it
  - node:
      pkg: ecolc_bag
      exec: record
      name: ecolc_recorder
      if: $(var record)
      param:
        - {name: output, value: $(var bag)}

  - node:
      pkg: ecolc_estimator
      exec: estimator
      name: ecolc_estimator
      if: $(var vehicle_nodes)
      param:
        - {from: $(dirname)/../config/estimator.yaml}
        - {name: ego_wait_s, value: $(var ego_wait_s)}
        - {name: auth_key_file, value: $(var auth_key_file)}

  - node:
      pkg: ecolc_predictor
      exec: predictor
      name: ecolc_predictor
      if: $(var vehicle_nodes)
      param:
        - {from: $(dirname)/../config/predictor.yaml}
        - {name: lane_change_model, value: $(var lane_change_model)}
        - {name: horizon_s, value: $(var horizon_s)}
        - {name: input_wait_s, value: $(var input_wait_s)}
        - {name: auth_key_file, value: $(var auth_key_file)}

  - node:
      pkg: ecolc_controller
      exec: controller
      name: ecolc_controller
      if: $(var vehicle_nodes)
      param:
        - {from: $(dirname)/../config/controller.yaml}
        - {name: horizon_s, value: $(var horizon_s)}
        - {name: map_stop_line_m, value: $(var map_stop_line_m)}
        - {name: prediction_wait_s, value: $(var prediction_wait_s)}
        - {name: mpc.timeout_s, value: $(var mpc_timeout_s)}
        - {name: auth_key_file, value: $(var auth_key_file)}

  - node:
      pkg: sumo_bridge
      exec: bridge
      name: sumo_bridge
      on_exit: shutdown
      param:
        - {from: $(dirname)/../config/bridge.yaml}
        - {name: scenario, value: $(var scenario)}
        - {name: run_dir, value: $(var run_dir)}
        - {name: cav_mode, value: $(var cav_mode)}
        - {name: clock_mode, value: $(var clock_mode)}
        - {name: realtime_factor, value: $(var realtime_factor)}
        - {name: lockstep_timeout_s, value: $(var lockstep_timeout_s)}
        - {name: start_delay_s, value: $(var start_delay_s)}
        - {name: peer_wait_s, value: $(var peer_wait_s)}
        - {name: auth_key_file, value: $(var auth_key_file)}
        # with the vehicle nodes running, every lockstep step also waits for the
        # step's estimate and, on the prediction grid, its prediction
        - {name: wait_for_estimate, value: $(var vehicle_nodes)}
        - {name: wait_for_prediction, value: $(var vehicle_nodes)}
