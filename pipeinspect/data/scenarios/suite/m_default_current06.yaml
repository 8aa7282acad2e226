# The default scenario with a 0.6 m/s current across the pipe.
# Leixões marina, Porto: one ~600 m pipeline on a ~30 m deep sandy seabed, with a 40 m buried
# gap, somewhere in a 1.4 km x 1.2 km survey box. The mission must find it with side-scan
# sonar, track it end to end and image it.
name: m-default-current06
origin: {lat: 41.1850, lon: -8.7062}
seabed:
  kind: slope
  depth: 30.0
  slope_north: 0.002        # gently deepening offshore (north)
  slope_east: 0.0
pipelines:
  - name: outfall
    points: [[250.0, -175.0], [520.0, -55.0], [800.0, 65.0]]   # local [north, east] m
    diameter: 0.6
    buried:
      - {start: 280.0, end: 320.0, burial: 1.0}
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1400.0, width: 1200.0}
restricted_zones:
  - name: harbour-channel
    polygon: [[-300.0, 1100.0], [1500.0, 1100.0], [1500.0, 1300.0], [-300.0, 1300.0]]
    warning_distance: 25.0
current: {north: -0.244, east: 0.548}   # 0.6 m/s straight across the pipe
vehicle:
  start: [0.0, 0.0]
  start_heading: 300.0
  cruise_speed: 1.5
  battery: {capacity_wh: 1400.0, low_percent: 15.0}
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}   # DVL-aided INS, 0.1 % of distance
mission:
  pipelines: first   # one known pipe: inspect it, then home (the default, all, surveys on for others)
  survey_hstep: 80.0
  max_mission_time: 28800.0
