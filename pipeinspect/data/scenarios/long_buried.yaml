# One pipeline with a long (90 m) buried stretch: the local search must bridge it.
name: leixoes-long-buried
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 32.0}
pipelines:
  - name: trunk
    points: [[300.0, -120.0], [900.0, 140.0]]
    diameter: 0.8
    buried:
      - {start: 250.0, end: 340.0, burial: 1.0}
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1400.0, width: 1200.0}
vehicle:
  start: [0.0, 0.0]
  start_heading: 300.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, local_search_length: 160.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
