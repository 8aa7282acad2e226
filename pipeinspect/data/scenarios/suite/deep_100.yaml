# 100 m of water at the edge of the Norwegian Trench: the vehicle spends minutes diving to its
# survey altitude and surfacing at the end; colder, clearer water, a gently sloping bed.
name: suite-deep-100
origin: {lat: 58.9000, lon: 2.9000}
seabed: {kind: slope, depth: 100.0, slope_north: 0.004, rock_density: 0.004}
pipelines:
  - name: trunkline
    points: [[300.0, -100.0], [600.0, 60.0], [880.0, 180.0]]
    diameter: 0.9
survey_area: {north: 0.0, east: -250.0, bearing: 0.0, length: 1200.0, width: 900.0}
current: {north: 0.05, east: 0.10}
vehicle:
  start: [0.0, -230.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
sensors:
  camera: {visibility_m: 12.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
