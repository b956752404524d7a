# Middleware round-trip probe (hlwnet doctor, hlwnet bench graph).

uint64 seq                          # per-publisher sequence number: 1, 2, 3, ...
uint64 run_id                       # the run this belongs to (hlwnet run; 0 = none)
builtin_interfaces/Time sent        # wall clock when the origin sent it
builtin_interfaces/Time echoed      # wall clock when the echo sent it back (zero on the way out)
uint64 echo_of                      # seq of the ping this message echoes (0 on the way out)
string origin                       # node name of the sender
uint8[] payload                     # optional padding to probe larger messages
