# A gridded bathymetry (grid_canyon.npz, 25 m cells, 40-85 m deep): a pipe crossing a submarine
# channel off Nazaré, so the seabed under it falls and rises by ~35 m (made by
# scripts/make_suite_grid.py, deterministic).
name: suite-grid-canyon
origin: {lat: 39.5800, lon: -9.1500}
seabed: {kind: grid, grid_file: grid_canyon.npz}
pipelines:
  - name: canyon-crossing
    points: [[250.0, -50.0], [500.0, 150.0], [800.0, 300.0]]
    diameter: 0.6
survey_area: {north: 0.0, east: -250.0, bearing: 0.0, length: 1100.0, width: 900.0}
current: {north: 0.10, east: 0.05}
vehicle:
  start: [0.0, -230.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
