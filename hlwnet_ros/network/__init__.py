"""Resource allocation, throughput, satisfaction and handover kinds (MODEL.md §3).

``allocation`` turns an association into TDMA time shares and per-UE throughput;
``handover`` classifies association changes as horizontal or vertical handovers.

The rest are the graph nodes' pure per-step cores (no middleware, time as an argument):
``ap_membership`` (an AP), ``decision_queue`` and ``ue_step`` (a lockstep UE agent),
``ue_realtime_step`` (a realtime one), ``lockstep_step`` and ``realtime_step`` (room_sim).
"""

from hlwnet_ros.network.allocation import (
    ap_loads, mean_satisfaction, satisfaction, time_shares, ue_throughput)
from hlwnet_ros.network.handover import classify, count_handovers, handover_kinds

__all__ = ['ap_loads', 'classify', 'count_handovers', 'handover_kinds', 'mean_satisfaction',
           'satisfaction', 'time_shares', 'ue_throughput']
