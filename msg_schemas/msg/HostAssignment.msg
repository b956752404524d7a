# A network-centric load-balancing decision for all UEs (e.g. game theory every interval).
# lb_controller -> /hlwnet/host_assignment. Reliable.
# Validate: len(hosts) == n_ues, every host in [-1, A).

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the snapshot the decision used
uint64 step                         # simulation step of that snapshot
uint16 n_ues                        # N
int32[] hosts                       # (N,) chosen host AP of every UE
string policy                       # policy name, e.g. 'gt'
float64 decision_runtime_s          # wall-clock time the decision took, seconds
uint32 iterations                   # policy iterations (e.g. GT rounds); 0 = n/a
uint64 effect_step                  # step at which the hosts take effect (step + runtime lag)
