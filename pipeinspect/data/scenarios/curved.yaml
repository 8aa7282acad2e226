# A curved pipeline (an S-bend around a rock outcrop) with a partly buried and a fully buried stretch.
name: leixoes-curved
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 28.0, slope_north: 0.003}
pipelines:
  - name: s-bend
    points: [[300.0, -100.0], [400.0, -60.0], [480.0, 0.0], [540.0, 80.0], [620.0, 140.0], [720.0, 170.0], [820.0, 170.0]]
    diameter: 0.5
    buried:
      - {start: 150.0, end: 190.0, burial: 0.5}
      - {start: 400.0, end: 430.0, burial: 1.0}
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1400.0, width: 1200.0}
current: {north: 0.0, east: 0.15}
vehicle:
  start: [0.0, 0.0]
  start_heading: 300.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
