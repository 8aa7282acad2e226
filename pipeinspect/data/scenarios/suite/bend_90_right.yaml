# A right-angle bend (90° to the right), with the corner half buried where the pipe was trenched.
name: suite-bend-90-right
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 30.0, slope_north: 0.002}
pipelines:
  - name: dogleg
    points: [[250.0, -150.0], [700.0, -150.0], [700.0, 350.0]]   # north, then east
    diameter: 0.6
    buried:
      - {start: 430.0, end: 470.0, burial: 0.5}
survey_area: {north: 0.0, east: -300.0, bearing: 0.0, length: 1200.0, width: 1000.0}
current: {north: 0.05, east: 0.10}
vehicle:
  start: [0.0, -280.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
