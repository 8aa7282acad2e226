# Crossing angle 90°: a survey planned across the expected route (as real surveys are): the pipe
# runs east-west, the rows north-south, so each row sees the pipe as a short streak across range.
name: suite-cross-90
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 30.0, slope_north: 0.002}
pipelines:
  - name: cable-duct
    points: [[620.0, -120.0], [620.0, 560.0]]
    diameter: 0.4
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1200.0, width: 900.0}
current: {north: 0.05, east: 0.10}
vehicle:
  start: [0.0, -180.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
