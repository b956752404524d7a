# Static layout of the network and of the run; published once, transient-local.
# room_sim -> /hlwnet/topology (late joiners and the recorder still receive it).
# Validate: len(ap_positions_m) == 3 * n_aps, len(ap_types) == n_aps, 0 <= wifi_index < n_aps.

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of publication
uint16 n_aps                        # A
uint16 n_ues                        # N
int32 wifi_index                    # index of the WiFi AP
float64[] ap_positions_m            # (3A,) x0, y0, z0, x1, ... metres
uint8[] ap_types                    # (A,) AP type 1..4 of every AP
float64 room_length_m               # room extent along x, metres
float64 room_width_m                # room extent along y, metres
float64 room_height_m               # room height, metres
float64 step_s                      # simulation step, seconds
string scenario_name                # preset the scenario came from
string physics_hash                 # Scenario.physics_hash(): map and model compatibility key
string scenario_json                # the full Scenario as JSON (reproducibility)
string run_json                     # the run configuration as JSON (policy, seed, ...)
