# A 0.6 m/s tidal current straight across a pipe heading 30° (current towards 120°), near the
# Strait of Gibraltar's Atlantic approach: the vehicle crabs on every leg along the pipe.
name: suite-current-cross-06
origin: {lat: 36.0500, lon: -6.0500}
seabed: {kind: slope, depth: 40.0, slope_north: -0.003}
pipelines:
  - name: tidal-line
    points: [[300.0, -50.0], [819.6, 250.0]]
    diameter: 0.6
survey_area: {north: 0.0, east: -250.0, bearing: 0.0, length: 1200.0, width: 900.0}
current: {north: -0.30, east: 0.52}   # 0.6 m/s towards 120°
vehicle:
  start: [0.0, -230.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
