# A poor INS: navigation drift 1 % of distance, a pipe found late in a long survey (the far side
# of the box), so the navigation error at first sighting is tens of metres.
name: suite-drift-10
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 30.0, slope_north: 0.002}
pipelines:
  - name: far-outfall
    points: [[300.0, 620.0], [850.0, 780.0]]
    diameter: 0.6
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1200.0, width: 1100.0}
current: {north: 0.05, east: 0.05}
vehicle:
  start: [0.0, -180.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.01, random_walk: 0.03, gps_sigma: 1.5}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
