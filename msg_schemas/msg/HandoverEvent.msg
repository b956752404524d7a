# One finished handover attempt with a wall-clock stamp for each signalling leg.
# ue_agent -> /hlwnet/handover_events, after the last leg. Reliable.
# A leg that did not happen has a zero wall stamp. The handover_id matches the
# AdmitHandover / ReleaseHandover calls of the same attempt. The *_sim stamps are the same
# legs in simulation time (a leg happened when its wall stamps are set: sim time 0 is a
# valid stamp at step 0).

uint8 KIND_INITIAL = 0              # first association (from_ap = -1)
uint8 KIND_HHO = 1                  # horizontal: LiFi to LiFi
uint8 KIND_VHO = 2                  # vertical: LiFi to WiFi or back
uint8 OUTCOME_COMPLETED = 0         # admitted and the old AP released the UE
uint8 OUTCOME_REJECTED = 1          # the target AP refused
uint8 OUTCOME_TIMEOUT = 2           # a service call timed out
uint8 OUTCOME_RELEASE_FAILED = 3    # admitted, but the old AP did not confirm the release

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
uint64 handover_id                  # unique per run: (ue_id << 32) | per-UE attempt counter
builtin_interfaces/Time stamp       # simulation time of the decision
uint64 step                         # simulation step of the decision
int32 ue_id
int32 from_ap                       # -1 for an initial association
int32 to_ap
uint8 kind                          # KIND_*
uint8 outcome                       # OUTCOME_*
builtin_interfaces/Time request_sent        # wall clock: UE sent AdmitHandover
builtin_interfaces/Time ap_received         # wall clock: target AP received it
builtin_interfaces/Time ap_committed        # wall clock: target AP committed the admission
builtin_interfaces/Time response_received   # wall clock: UE received the response
builtin_interfaces/Time old_ap_released     # wall clock: old AP released the UE
builtin_interfaces/Time request_sent_sim        # sim time of each leg (see above)
builtin_interfaces/Time ap_received_sim
builtin_interfaces/Time ap_committed_sim        # with a backhaul delay: the commit, later
builtin_interfaces/Time response_received_sim   # the UE acts on the reply at the commit
builtin_interfaces/Time old_ap_released_sim
uint64 commit_step                  # lockstep: the step from which the target serves the UE
