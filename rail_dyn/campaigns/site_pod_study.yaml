# PoD of 50 and 80 mm flats on the short zone (6 crib circuits a rail, sleepers 1-7) and on
# the long site (12, sleepers 1-13) at 40-140 km/h, each flat where a random first contact
# puts it on the tread: 2 x 5 x 2 x 6 = 120 passages, each scored by the built-in detector
# reading each wheel's whole load pulse (label pulse, the default) and only between the
# gauges (label gauge): the PoD and cross-talk figures of docs/sites.md.
description: "PoD of 50/80 mm flats: short zone vs long site at 40-140 km/h; pulse vs gauge reading"
base: wayside_wild_long
axes:
  site.cribs: [6, 12]
  speed_kmh: [40.0, 65.0, 90.0, 115.0, 140.0]
  defects.0.length_m: [0.05, 0.08]
  defects.0.first_contact_m: {uniform: [0.0, 2.87]}
repeat: 6
seed: 23
detectors:
  - {name: crib, label: pulse}
  - {name: crib, label: gauge, params: {window: gauge}}
