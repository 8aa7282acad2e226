# A pipe with an 80 deg bend to the left halfway along (250 m + 250 m), a 20 m buried stretch
# just after the bend; survey rows cross the first leg at 45 deg. The local search must find the
# second leg wherever it turned, and the mission image both legs.
name: m-bend80
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 25.0}
pipelines:
  - name: bend
    points: [[150.0, 0.0], [400.0, 0.0], [443.4, -246.2]]
    diameter: 0.5
    buried:
      - {start: 260.0, end: 280.0, burial: 1.0}
survey_area: {north: 0.0, east: -300.0, bearing: 45.0, length: 500.0, width: 450.0}
current: {north: 0.05, east: 0.05}
vehicle:
  start: [0.0, -300.0]
  start_heading: 45.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 9000.0, pipelines: first}   # one known pipe: inspect it, then home
