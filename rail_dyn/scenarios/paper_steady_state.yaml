# Paper section 4.1 / Fig. 8: smooth rails and wheels, symmetric vehicle, uniform track.
# Fig. 9 repeats it at other speeds: override speed_kmh (54 ... 160).
description: "Steady-state interaction, smooth track and wheels (Hou et al. 2003, Figs. 8-9)"
speed_kmh: 160.0
distance_m: 4.0
