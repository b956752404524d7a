"""The physical channel of an HLWNet: AP layout, LiFi and WiFi channels, SINR map, capacity.

Modules (MODEL.md §1-§3, §10):

* :mod:`geometry`: AP positions and types in the paper's numbering, map grids, wall cells;
* :mod:`lifi_channel`: Lambertian LoS and first-order wall reflections (DC gains), with
  the compiled wall-to-UE loop in :mod:`nlos_kernel`;
* :mod:`interference`: 4-colour / full / no co-channel interference and the LiFi SINR;
* :mod:`wifi_channel`: breakpoint path loss, frozen per-cell fading, WiFi SNR;
* :mod:`sinr_model`: the whole model at arbitrary positions (unclipped dB);
* :mod:`sinr_map`: the grid map with nearest-cell lookup and its disk cache;
* :mod:`channel`: :func:`make_channel`, one API for map and exact evaluation;
* :mod:`capacity`: Shannon and the paper's LiFi capacity;
* :mod:`map_plot`: the best-AP SINR and SSS association PNG of ``hlwnet channel map``.
"""
