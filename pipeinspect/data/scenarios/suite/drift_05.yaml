# A lower-grade INS: navigation drift 0.5 % of the distance travelled submerged (no DVL bottom
# lock), on the default Leixões pipe. Stored positions drift metres off the pipe over a survey.
name: suite-drift-05
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 30.0, slope_north: 0.002}
pipelines:
  - name: outfall
    points: [[250.0, -175.0], [520.0, -55.0], [800.0, 65.0]]
    diameter: 0.6
    buried:
      - {start: 280.0, end: 320.0, burial: 1.0}
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1400.0, width: 1200.0}
current: {north: 0.05, east: 0.10}
vehicle:
  start: [0.0, 0.0]
  start_heading: 300.0
  navigation: {drift_fraction: 0.005, random_walk: 0.02, gps_sigma: 1.5}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
