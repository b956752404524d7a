# State and resource allocation of one access point.
# access_point -> /ap_<ap_id>/state, every step after the AP finished its step. Reliable.
# Validate: len(attached_ues) == len(time_share) == n_attached, sum(time_share) <= 1.

uint8 AP_TYPE_I = 1                 # LiFi AP types I..III and WiFi type IV (MODEL.md section 8.1)
uint8 AP_TYPE_II = 2
uint8 AP_TYPE_III = 3
uint8 AP_TYPE_IV = 4

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time stamp       # simulation time of the step
uint64 step                         # simulation step index this state holds for
int32 ap_id                         # 0-based AP index (WiFi = last)
uint8 ap_type                       # 1..4, see AP_TYPE_*
uint16 n_attached                   # number of attached UEs
int32[] attached_ues                # (n_attached,) UE ids, ascending
float64[] time_share                # (n_attached,) TDMA share rho of each attached UE
uint64 handovers_admitted           # admissions since start
uint64 handovers_released           # releases since start
