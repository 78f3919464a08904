# The detector's error statistics: seeded random draws of speed, car-body load, flat length
# and where on the tread the flat is, 48 cases (96 wheel passages on the flat's side).
description: "random flats over speeds and loads: the crib detector's errors and levels"
base: wayside_wheel_flat
axes:
  speed_kmh: {uniform: [40.0, 140.0]}
  vehicle.car_body_mass_kg: {uniform: [20000.0, 60000.0]}
  defects.0.length_m: {uniform: [0.01, 0.08]}
  defects.0.first_contact_m: {uniform: [0.6, 1.4]}
repeat: 48
seed: 14
detector: crib
