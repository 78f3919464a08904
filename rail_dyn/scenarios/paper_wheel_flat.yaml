# Paper section 4.2 / Figs. 10-11: one fresh flat (eq. 9) on the left leading wheel.
# The flat's length and the speed are lost with the figures; 50 mm is a usual test size, and
# 100 km/h is a speed at which this track lets the wheel leave the rail, as the paper's text
# describes (in this track a 50 mm flat keeps contact up to about 80 km/h).
description: "50 mm fresh wheel flat on the left leading wheel (Hou et al. 2003, Figs. 10-11)"
speed_kmh: 100.0
distance_m: 2.0
defects:
  - type: wheel_flat
    wheel: w1_left
    length_m: 0.05
    shape: fresh
    first_contact_m: 1.2
sensors:
  - {name: rail_left_1p2, kind: rail, rail: left, chainage_m: 1.2}
  - {name: rail_right_1p2, kind: rail, rail: right, chainage_m: 1.2}
  - {name: sleeper_2, kind: sleeper, sleeper_index: 2}
