# The paper's flat (paper_wheel_flat) run over an instrumented wayside zone: rail-seat load
# sensors on sleepers 1..7 (3.6 m, more than one wheel circumference of 2.87 m) on both rails
# and a rail accelerometer in each crib of the left rail. The run lasts until both wheelsets
# have left the zone.
extends: paper_wheel_flat
description: "50 mm flat on w1_left over a wayside impact detector zone (sleepers 1-7)"
distance_m: 6.6
output:
  sleepers: false
sensors:
  - {name: sleeper_1, kind: sleeper, sleeper_index: 1}
  - {name: sleeper_2, kind: sleeper, sleeper_index: 2}
  - {name: sleeper_3, kind: sleeper, sleeper_index: 3}
  - {name: sleeper_4, kind: sleeper, sleeper_index: 4}
  - {name: sleeper_5, kind: sleeper, sleeper_index: 5}
  - {name: sleeper_6, kind: sleeper, sleeper_index: 6}
  - {name: sleeper_7, kind: sleeper, sleeper_index: 7}
  - {name: rail_left_2p1, kind: rail, rail: left, chainage_m: 2.124}
  - {name: rail_right_2p1, kind: rail, rail: right, chainage_m: 2.124}
