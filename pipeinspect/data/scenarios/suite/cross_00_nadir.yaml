# Crossing angle 0°, the pipe exactly under a survey row: a route planned along the expected pipe,
# and right. The side-scan sees nothing straight below it (the nadir gap) and the neighbouring
# rows, 80 m away, are beyond its ~49 m ground range: the first pass finds nothing, and the
# survey is flown again half a row across (mission.survey_infill), which sees the pipe at 40 m.
name: suite-cross-00-nadir
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 32.0, slope_north: 0.002}
pipelines:
  - name: water-intake
    points: [[300.0, 200.0], [950.0, 200.0]]
    diameter: 0.5
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1300.0, width: 1000.0}
current: {north: 0.05, east: 0.05}
vehicle:
  start: [0.0, -150.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
