# A 0.3 m/s current along the pipe (towards 200°, the pipe runs 20°/200°): tracking one way is
# against the current, the way back with it.
name: suite-current-along-03
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 30.0, slope_north: 0.002}
pipelines:
  - name: outfall-b
    points: [[250.0, -100.0], [861.0, 122.4]]
    diameter: 0.6
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1200.0, width: 900.0}
current: {north: -0.28, east: -0.10}
vehicle:
  start: [0.0, -180.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
