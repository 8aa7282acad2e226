# A restricted zone (an anchorage) across the pipeline's route: the fail-safe must stop the mission.
name: leixoes-restricted-zone
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 30.0, slope_north: 0.002}
pipelines:
  - name: outfall
    points: [[250.0, -175.0], [520.0, -55.0], [800.0, 65.0]]
    diameter: 0.6
    buried: [{start: 280.0, end: 320.0, burial: 1.0}]
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1400.0, width: 1200.0}
restricted_zones:
  - name: anchorage
    polygon: [[620.0, -60.0], [620.0, 120.0], [700.0, 120.0], [700.0, -60.0]]
    warning_distance: 20.0
vehicle:
  start: [0.0, 0.0]
  start_heading: 300.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
