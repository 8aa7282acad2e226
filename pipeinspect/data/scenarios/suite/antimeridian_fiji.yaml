# Across the antimeridian: off Taveuni (Fiji), the survey box and the pipe straddle 180° of
# longitude, so waypoints on one side have longitudes near +180° and on the other near -180°.
name: suite-antimeridian-fiji
origin: {lat: -16.8000, lon: 179.9950}
seabed: {kind: constant, depth: 30.0}
pipelines:
  - name: island-link
    points: [[250.0, 150.0], [750.0, 850.0]]
    diameter: 0.4
survey_area: {north: 0.0, east: 0.0, bearing: 0.0, length: 1000.0, width: 1100.0}
current: {north: 0.05, east: -0.10}
vehicle:
  start: [0.0, 20.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
