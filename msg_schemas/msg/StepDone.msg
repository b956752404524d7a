# Step completion: the sender finished everything it does for simulation step `step`.
# Every ue_agent, access_point (and lb_controller) -> /hlwnet/step_done. The simulator
# advances to step + 1 only when every expected (role, entity_id) reported. Reliable.

uint8 ROLE_UE = 1
uint8 ROLE_AP = 2
uint8 ROLE_CONTROLLER = 3
uint8 ROLE_RECORDER = 4

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
builtin_interfaces/Time stamp       # simulation time of the step
uint64 step                         # the completed step
uint8 role                          # ROLE_*
int32 entity_id                     # ue_id for ROLE_UE, ap_id for ROLE_AP, else 0
float64 compute_s                   # wall-clock time the sender spent on the step, seconds
