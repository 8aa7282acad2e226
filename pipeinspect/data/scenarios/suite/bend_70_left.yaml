# A 70° bend to the left: a flowline on the Louisiana shelf (20 m) turning towards its platform.
name: suite-bend-70-left
origin: {lat: 29.1500, lon: -89.9000}
seabed: {kind: constant, depth: 20.0, sand_ripple_height: 0.05}
pipelines:
  - name: flowline
    points: [[200.0, 100.0], [600.0, 245.6], [792.8, 15.8]]   # legs at 20° then 310° (70° left)
    diameter: 0.35
survey_area: {north: 0.0, east: -300.0, bearing: 0.0, length: 1100.0, width: 900.0}
current: {north: 0.10, east: 0.05}
vehicle:
  start: [0.0, -280.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
