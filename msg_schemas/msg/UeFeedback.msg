# What a UE reports to the network when it updates (one message per update, not per step).
# ue_agent -> /hlwnet/ue_feedback. Counts towards the feedback cost; reliable.
# Validate: n_aps > 0, len(sinr_db) == n_aps, values finite, ue_id in [0, N).

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the update
uint64 step                         # simulation step of the update
int32 ue_id                         # 0-based UE index
uint16 n_aps                        # A (length of sinr_db)
float64[] sinr_db                   # (A,) SINR to every AP as measured at the update, dB
float64 rate_mbps                   # data-rate requirement, Mbps
float64 x_m                         # position, metres
float64 y_m
float64 vx_mps                      # velocity, m/s
float64 vy_mps
int32 previous_host_ap              # host AP before this update; -1 = none
int32 host_ap                       # host AP chosen at this update; -1 = none
float64 next_interval_s             # seconds until this UE's next update (user-centric); 0 = n/a
float64 decision_runtime_s          # wall-clock time the decision took, seconds (runtime lag)
uint64 effect_step                  # step at which host_ap takes effect (step + runtime lag)
