# A 1.5 km S-curve: a pipe laid around two outcrops, swinging 165 m either side of its mean route
# (headings from 67° through -8° and back to 67°).
name: suite-s-curve-1500
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: slope, depth: 28.0, slope_north: 0.003}
pipelines:
  - name: s-curve
    points: [[250.0, -150.0], [294.3, -46.9], [344.3, 46.1], [405.0, 120.7], [479.3, 171.8], [567.7, 198.4],
             [668.5, 203.6], [777.6, 194.2], [889.8, 179.8], [998.9, 170.4], [1099.7, 175.6], [1188.1, 202.2],
             [1262.4, 253.3], [1323.1, 327.9], [1373.1, 420.9], [1417.4, 524.0]]
    diameter: 0.5
survey_area: {north: 0.0, east: -300.0, bearing: 0.0, length: 1600.0, width: 1000.0}
current: {north: 0.0, east: 0.15}
vehicle:
  start: [0.0, -280.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 36000.0, pipelines: first}   # one known pipe: inspect it, then home
