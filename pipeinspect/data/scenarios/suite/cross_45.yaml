# Crossing angle 45°: rows north-south over a pipe heading north-east, off Sines (Portugal).
name: suite-cross-45
origin: {lat: 37.9300, lon: -8.9000}
seabed: {kind: slope, depth: 35.0, slope_east: -0.004}
pipelines:
  - name: sines-outfall
    points: [[350.0, 0.0], [774.3, 424.3]]
    diameter: 0.8
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1200.0, width: 1000.0}
current: {north: 0.10, east: -0.05}
vehicle:
  start: [0.0, -180.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
