# A lower-grade INS: navigation drift 0.5 % of distance travelled submerged. A 520 m pipe with
# a 30 deg bend in a 900 m x 800 m box; the inspection must still fly over the pipe.
name: m-drift05
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 30.0}
pipelines:
  - name: line
    points: [[200.0, -150.0], [450.0, -20.0], [650.0, 200.0]]
    diameter: 0.5
    buried:
      - {start: 150.0, end: 180.0, burial: 1.0}
survey_area: {north: 0.0, east: -300.0, bearing: 0.0, length: 900.0, width: 800.0}
current: {north: 0.05, east: 0.1}
vehicle:
  start: [0.0, -300.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.005, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 14400.0, pipelines: first}   # one known pipe: inspect it, then home
