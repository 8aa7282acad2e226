# A 0.6 m/s current straight across a 500 m pipe (pipe runs north, current sets east).
name: m-current06
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 30.0}
pipelines:
  - name: line
    points: [[150.0, 0.0], [650.0, 0.0]]
    diameter: 0.5
survey_area: {north: 0.0, east: -300.0, bearing: 60.0, length: 700.0, width: 500.0}
current: {north: 0.0, east: 0.6}
vehicle:
  start: [0.0, -300.0]
  start_heading: 60.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 14400.0, pipelines: first}   # one known pipe: inspect it, then home
