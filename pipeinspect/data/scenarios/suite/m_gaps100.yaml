# A 900 m pipe with a gentle S-bend and three buried stretches of 40, 100 and 60 m (the second
# straddling a bend) plus partial burial; the local search must bridge each gap.
name: m-gaps100
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 30.0}
pipelines:
  - name: gappy
    points: [[150.0, -200.0], [400.0, -150.0], [600.0, -50.0], [800.0, 0.0], [1000.0, 80.0]]
    diameter: 0.5
    buried:
      - {start: 180.0, end: 220.0, burial: 1.0}
      - {start: 420.0, end: 520.0, burial: 1.0}
      - {start: 560.0, end: 600.0, burial: 0.6}
      - {start: 700.0, end: 760.0, burial: 1.0}
survey_area: {north: 0.0, east: -400.0, bearing: 0.0, length: 1100.0, width: 600.0}
current: {north: 0.05, east: 0.1}
vehicle:
  start: [0.0, -400.0]
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 14400.0, pipelines: first}   # one known pipe: inspect it, then home
