# Step completion: the sender finished everything it does for simulation step `step`.
# Every ue_agent (and lb_controller) -> /hlwnet/step_done; room_sim (ROLE_SIMULATOR) ->
# /hlwnet/ues_done once every UE agent and the controller finished the step, which tells
# the access points to allocate. The simulator advances to step + 1 only when every
# expected sender reported (and every AP published its ApState of the step). Reliable.

uint8 ROLE_UE = 1
uint8 ROLE_AP = 2
uint8 ROLE_CONTROLLER = 3
uint8 ROLE_RECORDER = 4
uint8 ROLE_SIMULATOR = 5

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the step
uint64 step                         # the completed step
uint8 role                          # ROLE_*
int32 entity_id                     # ue_id for ROLE_UE, ap_id for ROLE_AP, else 0
float64 compute_s                   # wall-clock time the sender spent on the step, seconds
uint64 feedback_sent                # UE agents: UeFeedback messages published so far
                                    # (cumulative; the recorder waits for each of them)
uint64 steps_skipped                # realtime UE agents: steps by which their updates came
                                    # after the due step so far (cumulative)
