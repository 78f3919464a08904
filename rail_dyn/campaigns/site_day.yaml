# A day of traffic at the wayside zone of unit_train_100 (sleepers 1-7): unit and manifest
# trains of 286k coal cars, drawn until 3,000 cars (rail_dyn/model/traffic.py: TrafficSpec
# gives every default, its unit and source), each train one case with its own seeded defect
# population, at the accuracy-chosen step (docs/validation.md). Scored by the built-in
# detector. A smaller day: --set traffic.cars=300; another day: --set traffic.seed=1.
description: "A day at the site: 3,000 cars in unit and manifest trains, scored by the crib detector"
base: unit_train_100
set:
  integrator.dt_rule: accuracy
traffic:
  cars: 3000
  seed: 0
  hours: 24.0
  unit_fraction: 0.6
  unit_cars: [100, 120]
  manifest_cars: [50, 100]
  speed_kmh_mean: 70.0
  speed_kmh_sd: 12.0
  speed_kmh_range: [40.0, 97.0]
  flat_fraction: 0.01
  flat_length_m: [0.02, 0.08]
  shelling_fraction: 0.005
  out_of_round_fraction: 0.01
detectors:
  - {name: crib}
