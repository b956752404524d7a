"""Names, types and QoS of every topic and service of the graph (msg_schemas/TOPICS.md).

One place for the strings, so the nodes, the orchestrator's discovery wait and the
conformance checker cannot disagree about them.
"""

from hlwnet_ros.middleware.qos import (BEST_EFFORT_CLOCK, RELIABLE, RELIABLE_KEEP_ALL,
                                       TRANSIENT_LOCAL_TOPOLOGY)

PKG = 'hlwnet_msgs'

CLOCK = '/clock'
TOPOLOGY = '/hlwnet/topology'
SNAPSHOT = '/hlwnet/network_snapshot'
THROUGHPUT = '/hlwnet/throughput'
FEEDBACK = '/hlwnet/ue_feedback'
ASSIGNMENT = '/hlwnet/host_assignment'
HANDOVER_EVENTS = '/hlwnet/handover_events'
STEP_DONE = '/hlwnet/step_done'
UES_DONE = '/hlwnet/ues_done'
METRICS = '/hlwnet/metrics'
MARKERS = '/hlwnet/markers'
UE_POSES = '/hlwnet/ue_poses'
SATISFACTION = '/hlwnet/satisfaction'

CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
TYPES = {
    CLOCK: CLOCK_TYPE,
    TOPOLOGY: f'{PKG}/msg/Topology',
    SNAPSHOT: f'{PKG}/msg/NetworkSnapshot',
    THROUGHPUT: f'{PKG}/msg/StepThroughput',
    FEEDBACK: f'{PKG}/msg/UeFeedback',
    ASSIGNMENT: f'{PKG}/msg/HostAssignment',
    HANDOVER_EVENTS: f'{PKG}/msg/HandoverEvent',
    STEP_DONE: f'{PKG}/msg/StepDone',
    UES_DONE: f'{PKG}/msg/StepDone',
    METRICS: f'{PKG}/msg/Metrics',
    MARKERS: 'visualization_msgs/msg/MarkerArray',
    UE_POSES: 'geometry_msgs/msg/PoseArray',
    SATISFACTION: 'std_msgs/msg/Float64',
}
CHANNEL_STATE_TYPE = f'{PKG}/msg/ChannelState'
AP_STATE_TYPE = f'{PKG}/msg/ApState'
ADMIT_TYPE = f'{PKG}/srv/AdmitHandover'
RELEASE_TYPE = f'{PKG}/srv/ReleaseHandover'
INTERVAL_TYPE = f'{PKG}/srv/GetUpdateInterval'

#: QoS each writer offers. Everything the barrier or the metrics depend on is reliable;
#: topics many nodes write are read keep-all (keyless topics share one history). The
#: throughput is written keep-all too: in realtime the simulator does not wait for the
#: recorder, and a keep-last writer would drop the steps a busy recorder had not acked.
QOS = {
    # reliable: the recorder reads it reliably, so the bag has one Clock per step (a
    # best-effort writer lost 8 of 200 in a 6-UE lockstep run); rclpy's time source reads
    # it best-effort (CLOCK_READER_QOS), which matches a reliable writer
    CLOCK: RELIABLE_KEEP_ALL,
    TOPOLOGY: TRANSIENT_LOCAL_TOPOLOGY,
    SNAPSHOT: RELIABLE(10),
    THROUGHPUT: RELIABLE_KEEP_ALL,
    FEEDBACK: RELIABLE_KEEP_ALL,
    ASSIGNMENT: RELIABLE_KEEP_ALL,
    HANDOVER_EVENTS: RELIABLE_KEEP_ALL,
    STEP_DONE: RELIABLE_KEEP_ALL,
    UES_DONE: RELIABLE_KEEP_ALL,
    METRICS: RELIABLE(10),
    MARKERS: RELIABLE_KEEP_ALL,
    UE_POSES: RELIABLE_KEEP_ALL,
    SATISFACTION: RELIABLE_KEEP_ALL,
}
#: What a node's time source reads ``/clock`` with (rclpy's TimeSource profile).
CLOCK_READER_QOS = BEST_EFFORT_CLOCK

#: What the visualizer publishes (``hlwnet run --no-markers`` leaves them out).
VISUALIZER_TOPICS = (MARKERS, UE_POSES, SATISFACTION)
CHANNEL_STATE_QOS = RELIABLE(10)
AP_STATE_QOS = RELIABLE(10)
#: Their readers keep all: they trigger a step, and a flood of stale or forged samples
#: must not evict the live one from a keep-last history before the checks drop it.
CHANNEL_STATE_READER_QOS = RELIABLE_KEEP_ALL
AP_STATE_READER_QOS = RELIABLE_KEEP_ALL
#: What the recorder reads with: everything keep-all, so bursts are never overwritten.
RECORDER_QOS = RELIABLE_KEEP_ALL

SIM_NODE = 'room_sim'
RECORDER_NODE = 'metrics_recorder'
CONTROLLER_NODE = 'lb_controller'
VISUALIZER_NODE = 'visualizer'


def ue_node(ue_id: int) -> str:
    """Node name of UE ``ue_id``'s agent."""
    return f'ue_{ue_id}'


def ap_node(ap_id: int) -> str:
    """Node name of access point ``ap_id``."""
    return f'ap_{ap_id}'


def channel_state(ue_id: int) -> str:
    """Channel-state topic of UE ``ue_id``."""
    return f'/ue_{ue_id}/channel_state'


def ap_state(ap_id: int) -> str:
    """State topic of AP ``ap_id``."""
    return f'/ap_{ap_id}/state'


def admit_service(ap_id: int) -> str:
    """Handover admission service of AP ``ap_id``."""
    return f'/ap_{ap_id}/admit_handover'


def release_service(ap_id: int) -> str:
    """Release service of AP ``ap_id`` (the last leg of a handover)."""
    return f'/ap_{ap_id}/release'


def interval_service(ap_id: int) -> str:
    """MSNN update-interval service of AP ``ap_id``."""
    return f'/ap_{ap_id}/get_update_interval'
