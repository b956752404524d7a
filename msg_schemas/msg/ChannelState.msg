# Channel state of one UE at one simulation step.
# room_sim -> /ue_<ue_id>/channel_state, every step. Lockstep-critical: reliable.
# Validate: n_aps > 0 and len(sinr_db) == len(capacity_mbps) == n_aps, all values finite.

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ... (gaps = loss)
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the step
uint64 step                         # simulation step index (0-based)
int32 ue_id                         # 0-based UE index
uint16 n_aps                        # number of APs A (length of the two arrays below)
float64[] sinr_db                   # (A,) clipped SINR to every AP, dB; index = AP id
float64[] capacity_mbps             # (A,) link capacity to every AP, Mbps
float64 rate_mbps                   # data-rate requirement R of the UE, Mbps
float64 x_m                         # position, metres
float64 y_m
float64 vx_mps                      # velocity, m/s (speed and heading follow from it)
float64 vy_mps
int32 host_ap                       # host AP in effect at this step as the simulator sees it; -1 = none
