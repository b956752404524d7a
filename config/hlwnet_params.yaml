# Example ROS 2 params file of the hlwnet node graph.
#
#   ros2 launch hlwnet_ros hlwnet.launch.py params_file:=config/hlwnet_params.yaml
#   ros2 run hlwnet_ros ue_agent --ros-args -r __node:=ue_3 -p ue_id:=3 \
#       --params-file config/hlwnet_params.yaml
#
# `hlwnet run` writes the same layout to <out>/params.yaml. Values under /** reach every
# node; a node-specific block (e.g. /ap_16) overrides them for that node only. Every node
# builds its scenario and run from these, so all nodes must get the same values.
/**:
  ros__parameters:
    use_sim_time: true            # room_sim publishes /clock; every node follows it
    scenario: ji2024              # preset (ji2024, paper) or a scenario YAML file
    scenario_set: ''              # overrides, e.g. 'step_s=0.01; allocation=pf'
    policy: ms-atcnn              # sss, sss-ttt, atcnn, ms-atcnn: agents; gt: lb_controller
    interval_s: 0.0               # network-centric policies only (e.g. 0.44 for gt), s
    n_ues: 20                     # UE agents ue_0 .. ue_19
    speed_mps: 5.0                # average UE speed, m/s
    mobility: rwp                 # rwp | gauss-markov | random-walk
    duration_s: 10.0              # simulated time, s
    seed: 1                       # trial seed (mobility, traffic and policy streams)
    condition_info: oracle        # oracle | last-reported
    runtime_lag: ideal            # ideal | measured | ji2024
    policy_options: ''            # e.g. 'msnn_criterion=paper; msnn_models=/path/to/models'
    step_timeout_s: 30.0          # a node silent for this long in a step is declared lost
    service_timeout_s: 10.0       # a handover / MSNN call gives up after this long, s
    expect_recorder: true         # room_sim waits for metrics_recorder before step 0
    output_dir: /tmp/hlwnet_run   # room_sim.json and summary.json go here

/metrics_recorder:
  ros__parameters:
    publish_every: 100            # steps between two /hlwnet/metrics messages
    finish_timeout_s: 10.0        # wait this long for late reports after the last step
