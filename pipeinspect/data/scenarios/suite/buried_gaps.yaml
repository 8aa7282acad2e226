# A 1 km pipe in the southern Baltic with four fully buried stretches (20, 60, 100 and 40 m) and
# partial burial around them, as a pipe self-buries in mobile sand.
name: suite-buried-gaps
origin: {lat: 54.6000, lon: 13.8000}
seabed: {kind: constant, depth: 25.0, sand_ripple_height: 0.05}
pipelines:
  - name: baltic-line
    points: [[200.0, -100.0], [1140.0, 242.0]]   # ~1 km at 20°
    diameter: 0.6
    buried:
      - {start: 140.0, end: 150.0, burial: 0.5}
      - {start: 150.0, end: 170.0, burial: 1.0}
      - {start: 300.0, end: 330.0, burial: 0.6}
      - {start: 330.0, end: 390.0, burial: 1.0}
      - {start: 390.0, end: 420.0, burial: 0.5}
      - {start: 540.0, end: 640.0, burial: 1.0}
      - {start: 640.0, end: 700.0, burial: 0.7}
      - {start: 820.0, end: 860.0, burial: 1.0}
survey_area: {north: 0.0, east: -300.0, bearing: 0.0, length: 1400.0, width: 900.0}
current: {north: 0.05, east: 0.05}
vehicle:
  start: [0.0, -280.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
