# A large box (2 x 1.8 km) with the pipe in its far corner from the start: the survey covers
# nearly all of it before the first sighting (hours of dead reckoning).
name: suite-far-corner
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 35.0, slope_north: 0.002}
pipelines:
  - name: corner-line
    points: [[1500.0, 1420.0], [1880.0, 1540.0]]
    diameter: 0.6
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 2000.0, width: 1800.0}
current: {north: 0.05, east: 0.05}
vehicle:
  start: [0.0, -180.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 90.0, max_mission_time: 43200.0, pipelines: first}   # one known pipe: inspect it, then home
