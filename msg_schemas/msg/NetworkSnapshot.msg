# The whole network at one simulation step: the 'oracle' condition information.
# room_sim -> /hlwnet/network_snapshot, one message per step (not one per UE pair).
# Matrices are flattened row-major: element (ue, ap) is at index ue * n_aps + ap.
# Validate: len(sinr_db) == len(capacity_mbps) == n_ues * n_aps,
#           len(rates_mbps) == len(association) == n_ues,
#           len(positions_m) == len(velocities_mps) == 2 * n_ues.

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the step
uint64 step                         # simulation step index (0-based)
uint16 n_ues                        # N
uint16 n_aps                        # A
float64[] sinr_db                   # (N*A) clipped SINR, dB
float64[] capacity_mbps             # (N*A) link capacity, Mbps
float64[] rates_mbps                # (N,) data-rate requirements, Mbps
int32[] association                 # (N,) host AP in effect at this step; -1 = none
float64[] positions_m               # (2N,) x0, y0, x1, y1, ... metres
float64[] velocities_mps            # (2N,) vx0, vy0, vx1, vy1, ... m/s
