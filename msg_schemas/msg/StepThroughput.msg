# Throughput every UE received in one simulation step.
# room_sim -> /hlwnet/throughput, every step. The metrics depend on it: reliable.
# Validate: len(throughput_mbps) == len(association) == n_ues.

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the step
uint64 step                         # simulation step index (0-based)
uint16 n_ues                        # N
float64[] throughput_mbps           # (N,) delivered throughput min(rho * C, R), Mbps
int32[] association                 # (N,) host AP used for the step; -1 = none
float64 network_throughput_mbps     # sum of throughput_mbps, Mbps
