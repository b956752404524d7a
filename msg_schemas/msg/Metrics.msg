# Running summary of the run so far.
# metrics_recorder -> /hlwnet/metrics, periodically and once at the end (is_final = true).
# Informational stream: best-effort is allowed for subscribers; published reliable.

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the summary
uint64 step                         # last simulation step included
uint16 n_ues                        # N
float64 network_throughput_mbps     # mean over steps of the summed UE throughput, Mbps
float64 mean_ue_throughput_mbps     # mean over steps and UEs, Mbps
float64 mean_satisfaction           # mean over steps and UEs of min(rho * C / R, 1)
float64 jain_fairness               # Jain's index of the per-UE mean throughput
uint64 handovers                    # completed handovers (all kinds)
uint64 horizontal_handovers         # HHO
uint64 vertical_handovers           # VHO
uint64 rejected_handovers
uint64 feedback_messages            # UE feedback messages received
float64 mean_update_interval_s      # mean next_interval_s over the feedback messages
float64 handover_latency_p50_ms     # request sent -> response received, wall clock
float64 handover_latency_p99_ms
uint64 lost_messages                # sequence-number gaps seen by the recorder
bool is_final                       # true on the last summary of the run
