# A 100-car unit train of loaded 286k-lb coal hoppers (rail_dyn/trains/unit_train_100.yaml,
# with its seeded defect population) past the wayside zone of wayside_wheel_flat at 100 km/h.
# The leading axle starts 3.6 m before the first crib; distance_m bounds the run, which ends
# with the last axle 1 m past the last sensor (passage_plan.TAIL_M).
extends: wayside_wheel_flat
description: "100-car loaded unit train past the wayside zone (sleepers 1-7)"
train: unit_train_100
defects: []
vehicle_start_m: -3.0
distance_m: 1630.0
