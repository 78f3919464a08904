# The classical picture: the impact of a fresh wheel flat against speed and flat length on
# the paper's truck over the wayside zone of wayside_wheel_flat (impact factor surface), and
# what the crib detector reads of it. 10 lengths x 8 speeds = 80 cases.
description: "fresh flat 10-100 mm x speed 20-160 km/h, paper truck, crib detector"
base: wayside_wheel_flat
axes:
  defects.0.length_m: {range: [0.01, 0.1], num: 10}
  speed_kmh: {range: [20.0, 160.0], num: 8}
detector: crib
