# A gentle 30° bend (to the right) halfway along an 800 m export line.
name: suite-bend-30
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 30.0, slope_north: 0.002}
pipelines:
  - name: export-line
    points: [[250.0, -100.0], [600.0, 27.4], [857.1, 333.8]]   # legs at 20° then 50°
    diameter: 0.6
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1300.0, width: 1000.0}
current: {north: 0.05, east: 0.10}
vehicle:
  start: [0.0, -180.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
