# An asymmetric rail defect: a crushed head (local dip) on the right rail only.
description: "Crushed rail head, 1 mm deep, 300 mm long, on the right rail at 1.5 m"
speed_kmh: 80.0
distance_m: 3.0
defects:
  - type: crushed_head
    rail: right
    position_m: 1.5
    length_m: 0.3
    depth_m: 1.0e-3
sensors:
  - {name: rail_right_1p5, kind: rail, rail: right, chainage_m: 1.5}
