# The southern and eastern hemisphere: off Perth (Western Australia), the pipe given in lat/lon.
name: suite-southern-perth
origin: {lat: -32.0500, lon: 115.6200}
seabed: {kind: slope, depth: 22.0, slope_east: -0.003}
pipelines:
  - name: perth-outfall
    points_latlon: [[-32.0471142, 115.6191529], [-32.0449499, 115.6209529], [-32.0418837, 115.622541]]
    diameter: 0.7
survey_area: {north: 0.0, east: -250.0, bearing: 0.0, length: 1200.0, width: 800.0}
current: {north: -0.10, east: 0.05}
vehicle:
  start: [0.0, -230.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
