"""The node graph's nodes: thin ROS 2 shells over the pure core.

* :mod:`.room_sim` - the physical world (physics, mobility, traffic, throughput, ``/clock``).
* :mod:`.access_point` - one AP: handover admission, TDMA allocation, its type's MSNN.
* :mod:`.ue_agent` - one UE: its policy's decisions and the handover signalling.
* :mod:`.lb_controller` - network-centric policies (GT) deciding for all UEs.
* :mod:`.metrics_recorder` - the run's metrics, live, and ``summary.json``.

Each module has a ``main()`` console-script entry point (``ros2 run hlwnet_ros NAME``).
Topic names and QoS are in :mod:`.topics`; the lockstep protocol is described in
``docs/node_graph.md``.
"""
