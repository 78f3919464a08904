# The 5-car mixed train (rail_dyn/trains/short_mixed_5.yaml: loaded and empty 286k coal cars
# and a paper car, the paper's 50 mm flat on car 2's axle 3 left) past the wayside zone of
# wayside_wheel_flat at the paper's 100 km/h. The leading axle starts 3.6 m before the first
# crib; distance_m bounds the run, which ends with the last axle 1 m past the last sensor
# (passage_plan.TAIL_M).
extends: wayside_wheel_flat
description: "5-car mixed train past the wayside zone (sleepers 1-7), one 50 mm flat"
train: short_mixed_5
defects: []
vehicle_start_m: -3.0
distance_m: 92.0
